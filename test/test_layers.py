"""The package's layering (setup.cfg, ``[importlinter]``), checked by import-linter.

The contracts: every module imports only from the layers below its own (``cli`` > ``ros`` |
``studies`` > ``bag`` | ``simulation`` > ``solver`` > ``model`` > ``config`` > ``jit`` |
``errors`` | ``progress``, each top-level module in exactly one layer); no import cycle
between sibling modules at any depth; rclpy and the ROS interface packages are reached only
through ``spacecraft_sim.ros``; matplotlib only through ``spacecraft_sim.studies.figures``.
"""
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_import_contracts_are_kept():
    lint = os.path.join(os.path.dirname(sys.executable), 'lint-imports')
    assert os.access(lint, os.X_OK), f'{lint} missing: run `make setup` (requirements.txt pins import-linter)'
    # the checkout first on the path, so that the contracts are checked on these sources
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [ROOT, os.environ.get('PYTHONPATH')])))
    res = subprocess.run([lint, '--no-cache', os.path.join(ROOT, 'setup.cfg')], cwd=ROOT,
                         env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
