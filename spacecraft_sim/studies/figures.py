"""Matplotlib (Agg) PNG figures equivalent to the paper's Figs. 8-23, from study histories.

Every function takes ``[(label, history)]`` (history: dict of arrays as saved by
``studies.runner.simulate_run``; runs that are missing or empty are skipped) and writes one PNG.
:func:`draw_study` draws the set of a study; :func:`time_history_figures` draws the
per-run time histories used by the ``plot`` subcommand too.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from spacecraft_sim.studies.metrics import dominant_frequency, post_latch_start, relative, spectrum  # noqa: E402

DPI = 110
STYLES = ('-', '--', '-.', ':', (0, (5, 1)), (0, (3, 1, 1, 1)), (0, (1, 1)), (0, (8, 2)))


def _ok(h) -> bool:
    return h is not None and len(h.get('t', ())) > 1


def _lines(ax, runs, channel, scale=1.0):
    for i, (label, h) in enumerate(runs):
        if _ok(h):
            ax.plot(h['t'], np.asarray(h[channel]) * scale, linestyle=STYLES[i % len(STYLES)],
                    lw=1.0, label=label)


def _finish(fig, path: Path) -> Path:
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def _zoom(ax, runs, channel, window, scale=1.0):
    """Zoomed panel ("local amplification") of ``channel`` over the time window."""
    t0, t1 = window
    for i, (label, h) in enumerate(runs):
        if not _ok(h):
            continue
        m = (h['t'] >= t0) & (h['t'] <= t1)
        if m.sum() >= 2:
            ax.plot(h['t'][m], np.asarray(h[channel])[m] * scale,
                    linestyle=STYLES[i % len(STYLES)], lw=0.8, label=label)
    ax.grid(alpha=0.3)


def _zoom_window(runs, length=4.0):
    end = max((h['t'][-1] for _, h in runs if _ok(h)), default=0.0)
    return (max(0.0, end - length), end)


def _side_by_side(runs, path, title, channels, ylabels, width):
    """Two time-history panels (one channel each) with a shared legend on the first."""
    fig, axs = plt.subplots(1, 2, figsize=(width, 3.8))
    for ax, ch in zip(axs, channels):
        _lines(ax, runs, ch)
    return _row_finish(fig, axs, ylabels, title, path)


def _row_finish(fig, axs, ylabels, title, path):
    """A row of time-history panels: axis labels, grids, a legend on the first, the title."""
    for ax, ylabel in zip(axs, ylabels):
        ax.set_xlabel('Time (s)')
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axs[0].legend(fontsize=7)
    fig.suptitle(title)
    return _finish(fig, Path(path))


def joint_angles(runs, path, title='Deployment angles'):
    return _side_by_side(runs, path, title, ('theta1', 'theta2'),
                         [f'Angular displacement of {n} (rad)'
                          for n in ('panel 1 (joint 1)', 'panel 2 (joint 2)')], 10)


def hub_attitude(runs, path, title='Attitude of the hub', zoom=True):
    """x, y, yaw of the hub (Fig. 10 a-c) and, below, the last 4 s enlarged (Fig. 10 d-f)."""
    win = _zoom_window(runs)
    zoom = zoom and win[1] > win[0]
    fig, axs = plt.subplots(2 if zoom else 1, 3, figsize=(14, 7.5 if zoom else 4), squeeze=False)
    for k, (ch, lab) in enumerate(zip(('x', 'y', 'yaw'), ('Displacement in X direction (m)',
                                                          'Displacement in Y direction (m)',
                                                          'Angular displacement in Z direction (rad)'))):
        ax = axs[0, k]
        _lines(ax, runs, ch)
        ax.set_xlabel('Time (s)')
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
        if zoom:
            _zoom(axs[1, k], runs, ch, win)
            axs[1, k].set_xlabel(f'Time (s), {win[0]:.1f}-{win[1]:.1f} s enlarged')
            axs[1, k].set_ylabel(lab.replace(' (', ', local (', 1), fontsize=8)
    axs[0, 0].legend(fontsize=7, loc='best')
    fig.suptitle(title)
    return _finish(fig, Path(path))


def channel_plot(runs, path, channel, ylabel, title):
    fig, ax = plt.subplots(figsize=(7, 4))
    _lines(ax, runs, channel)
    ax.set_xlabel('Time (s)')
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(title)
    return _finish(fig, Path(path))


def contact_forces(runs, path, title='Contact (impact) force at the clearance joints'):
    return _side_by_side(runs, path, title, ('contact1', 'contact2'),
                         [f'Contact force at joint {k} (N), sampled' for k in (1, 2)], 11)


def fft_plot(runs, path, channel='ccl_torque', title='Spectrum of the CCL torque', f_max=3.0):
    """Left: the whole run (dominated by the deployment transient); right: after both latches,
    with the dominant frequency and the bin width (1 / span) of each run."""
    fig, axs = plt.subplots(1, 2, figsize=(12, 4))
    for i, (label, h) in enumerate(runs):
        if not _ok(h):
            continue
        tl = post_latch_start(h)
        for ax, t0 in zip(axs, (0.0, tl)):
            if t0 is None or h['t'][-1] - t0 < 1.0:
                continue
            fr, a = spectrum(h['t'], h[channel], t_from=t0)
            if len(fr):
                m = fr <= f_max
                span = f'{t0:.1f}-{h["t"][-1]:.1f} s'
                if t0 > 0.0:      # the whole-run peak is the deployment ramp: not labelled
                    fd = dominant_frequency(h['t'], h[channel], t_from=t0)
                    span = f'peak {fd:.3f} Hz, bin {1.0 / (h["t"][-1] - t0):.3f} Hz, ' + span
                ax.plot(fr[m], a[m], linestyle=STYLES[i % len(STYLES)], lw=1.0,
                        label=f'{label} ({span})')
    for ax, what in zip(axs, ('whole run', 'after latching')):
        ax.set_xlabel('Frequency (Hz)')
        ax.set_ylabel('Amplitude (N m)')
        ax.grid(alpha=0.3)
        ax.set_title(what, fontsize=9)
        if ax.lines:
            ax.legend(fontsize=7)
    fig.suptitle(title)
    return _finish(fig, Path(path))


def relative_increments(runs, ref, path, title):
    """Figs. 16, 18: increments of x, y and yaw of the clearance runs over the ideal run."""
    fig, axs = plt.subplots(1, 3, figsize=(14, 4))
    for ax, ch in zip(axs, ('x', 'y', 'yaw')):
        for i, (label, h) in enumerate(runs):
            if _ok(h) and _ok(ref):
                t, d = relative(h, ref, ch)
                ax.plot(t, d, linestyle=STYLES[i % len(STYLES)], lw=1.0, label=label)
    return _row_finish(fig, axs, ('Relative increment in X (m)', 'Relative increment in Y (m)',
                                  'Relative yaw increment in Z (rad)'), title, path)


def time_history_figures(runs, out: Path, prefix: str) -> list:
    """The per-run time-history set (also the ``plot`` subcommand's output)."""
    out = Path(out)
    return [joint_angles(runs, out / f'{prefix}_joint_angles.png'),
            hub_attitude(runs, out / f'{prefix}_hub_attitude.png'),
            channel_plot(runs, out / f'{prefix}_ccl_torque.png', 'ccl_torque',
                         'CCL torque (N m)', 'Equivalent synchronous (CCL) torque'),
            channel_plot(runs, out / f'{prefix}_hub_torque.png', 'hub_torque',
                         'Torque on the hub (N m)', 'Torque the arrays exert on the hub'),
            fft_plot(runs, out / f'{prefix}_ccl_fft.png'),
            contact_forces(runs, out / f'{prefix}_contact_force.png')]


def draw_study(study, hs: dict, out: Path) -> list:
    """All figures of one study; returns the paths written."""
    out = Path(out)
    runs = [(label, hs.get(r.key)) for label, r in study.runs]
    ref = hs.get(study.reference.key) if study.reference else None
    n = study.name
    files = []
    if n == 'attitude':
        rigid, flex = runs[:2], runs[2:]
        files += [joint_angles(rigid, out / 'fig08_joint_angles_rigid.png',
                               'Fig. 8: deployment angles, rigid panels'),
                  joint_angles(flex, out / 'fig09_joint_angles_flexible.png',
                               'Fig. 9: deployment angles, flexible panels'),
                  hub_attitude(runs, out / 'fig10_hub_attitude.png',
                               'Fig. 10: hub x, y, yaw (below: the last 4 s enlarged)'),
                  channel_plot(runs, out / 'fig11_ccl_torque.png', 'ccl_torque', 'CCL torque (N m)',
                               'Fig. 11: equivalent synchronous (CCL) torque'),
                  channel_plot(runs, out / 'fig12_hub_torque.png', 'hub_torque',
                               'Torque on the hub (N m)', 'Fig. 12: torque acting on the hub'),
                  fft_plot(flex, out / 'fig13_ccl_fft.png',
                           title='Fig. 13: spectrum of the CCL torque, flexible panels')]
    elif n == 'clearance_number':
        files += [hub_attitude(runs + [('ideal (reference)', ref)], out / 'fig14_clearance_number_attitude.png',
                               'Fig. 14: hub attitude vs clearance number (rigid)'),
                  contact_forces(runs, out / 'fig15_clearance_number_contact.png',
                                 'Fig. 15: impact forces, clearance number'),
                  channel_plot(runs, out / 'fig15b_clearance_number_hub_torque.png', 'hub_torque',
                               'Torque on the hub (N m)', 'Torque on the hub, clearance number'),
                  relative_increments(runs, ref, out / 'fig14b_clearance_number_relative.png',
                                      'Increments over the ideal-joint rigid model')]
    elif n in ('clearance_size', 'material'):
        a, b = ('16', '17') if n == 'clearance_size' else ('18', '19')
        what = 'clearance size' if n == 'clearance_size' else 'local material'
        files += [relative_increments(runs, ref, out / f'fig{a}_{n}_relative_yaw.png',
                                      f'Fig. {a}: relative increments over the ideal joints, {what}'),
                  channel_plot(runs, out / f'fig{b}_{n}_hub_torque.png', 'hub_torque',
                               'Torque on the hub (N m)', f'Fig. {b}: torque on the hub, {what}'),
                  contact_forces(runs, out / f'fig{b}b_{n}_contact.png', f'Impact forces, {what}')]
    elif n == 'control':
        files += [hub_attitude(runs[0:2], out / 'fig20_control_rigid_attitude.png',
                               'Fig. 20: hub attitude, rigid, clearance joints, PD on/off'),
                  hub_attitude(runs[2:4], out / 'fig21_control_flexible_attitude.png',
                               'Fig. 21: hub attitude, flexible, clearance joints, PD on/off'),
                  joint_angles(runs[0:4], out / 'fig22_control_joint_angles.png',
                               'Fig. 22: deployment angles with and without control'),
                  fft_plot(runs[2:4], out / 'fig23_control_ccl_fft.png',
                           title='Fig. 23: CCL torque spectrum, flexible, PD on/off'),
                  hub_attitude(runs[4:], out / 'fig20b_control_ideal_attitude.png',
                               'Hub attitude, ideal joints, PD on/off (addition)'),
                  joint_angles(runs[4:], out / 'fig22b_control_ideal_joint_angles.png',
                               'Deployment angles, ideal joints, PD on/off (addition)'),
                  fft_plot(runs[6:8], out / 'fig23b_control_ideal_ccl_fft.png',
                           title='CCL torque spectrum, flexible, ideal joints, PD on/off (addition)')]
    return files
