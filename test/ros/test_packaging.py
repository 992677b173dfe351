"""The ament_python layout: what `ros2 run` and the ament index need after `make setup`.

`ros2 run PKG EXE` looks up PKG's prefix in the ament index (share/ament_index/
resource_index/packages/PKG under a prefix of AMENT_PREFIX_PATH) and runs
<prefix>/lib/PKG/EXE. We check exactly that, with ament_index_python, on the installed
package in .venv (the setup command installs it).
"""
import ast
import importlib
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
VENV = os.path.join(ROOT, '.venv')
EXECUTABLES = ['simulator', 'recorder', 'pd_controller', 'spacecraft_sim']
INSTALLED = os.path.isdir(os.path.join(VENV, 'lib', 'spacecraft_sim'))


def _setup_table(name: str):
    """A module-level constant of setup.py, read without running setup()."""
    tree = ast.parse(open(os.path.join(ROOT, 'setup.py')).read())
    consts = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name):
            consts[node.targets[0].id] = eval(compile(ast.Expression(node.value), 'setup.py', 'eval'),
                                              {}, dict(consts))
    return consts[name]


def test_every_executable_target_imports_from_the_checkout():
    """setup.py's entry points, the controller under its installed name included."""
    table = _setup_table('EXECUTABLES')
    assert sorted(table) == sorted(EXECUTABLES)
    assert table['pd_controller'].startswith('spacecraft_sim_controller.')
    for target in table.values():
        module, func = target.split(':')
        assert callable(getattr(importlib.import_module(module), func)), target
    assert importlib.import_module('spacecraft_sim_controller.pd_controller').__file__ == \
        os.path.join(ROOT, 'controller', 'pd_controller.py')


def test_the_offline_command_runs_from_any_directory(tmp_path):
    """A scenario by name, the CSV relative to the working directory (outside the checkout)."""
    env = dict(os.environ, PYTHONPATH=ROOT)
    res = subprocess.run([sys.executable, '-m', 'spacecraft_sim', 'simulate', '--config',
                          'flexible_clearance', '--duration', '0.01', '--csv', 'out.csv', '--quiet'],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    rows = (tmp_path / 'out.csv').read_text().splitlines()
    assert len(rows) == 3 and rows[0].startswith('t,')          # header, t = 0 and t = 0.01


def test_package_xml_is_format_3_ament_python():
    root = ET.parse(os.path.join(ROOT, 'package.xml')).getroot()
    assert root.get('format') == '3'
    assert root.findtext('name') == 'spacecraft_sim'
    assert root.find('export/build_type').text == 'ament_python'
    deps = {e.text for e in root.findall('exec_depend')}
    for key in ('rclpy', 'nav_msgs', 'sensor_msgs', 'geometry_msgs', 'std_srvs',
                'rosgraph_msgs', 'diagnostic_msgs', 'visualization_msgs', 'python3-numpy',
                'python3-scipy', 'python3-numba', 'python3-yaml'):
        assert key in deps


@pytest.mark.skipif(not INSTALLED, reason='package not installed: run `make setup`')
def test_ros2_run_resolves_every_executable():
    env = dict(os.environ, AMENT_PREFIX_PATH=VENV)
    code = ('from ament_index_python.packages import get_package_prefix, '
            'get_package_share_directory as s; print(get_package_prefix("spacecraft_sim")); '
            'print(s("spacecraft_sim"))')
    out = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True,
                         check=True).stdout.split()
    prefix, share = out
    assert os.path.isfile(os.path.join(share, 'package.xml'))
    assert os.path.isfile(os.path.join(share, 'config', 'rigid_ideal.yaml'))
    for exe in EXECUTABLES:
        path = os.path.join(prefix, 'lib', 'spacecraft_sim', exe)
        assert os.access(path, os.X_OK), path
    # the offline command through its ros2-run launcher, from another directory
    res = subprocess.run([os.path.join(prefix, 'lib', 'spacecraft_sim', 'spacecraft_sim'),
                          'simulate', '--help'], cwd='/', env=env, capture_output=True, text=True)
    assert res.returncode == 0 and '--config' in res.stdout


@pytest.mark.skipif(not INSTALLED, reason='package not installed: run `make setup`')
def test_the_installed_copy_finds_its_scenarios(tmp_path):
    """The installed package (no checkout on the path) finds flexible_clearance in its share
    directory and imports the controller by its installed name."""
    env = {k: v for k, v in os.environ.items() if k != 'PYTHONPATH'}
    launcher = os.path.join(VENV, 'lib', 'spacecraft_sim', 'spacecraft_sim')
    res = subprocess.run([launcher, 'simulate', '--config', 'flexible_clearance', '--duration',
                          '0.01', '--csv', 'out.csv', '--quiet'], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    assert len((tmp_path / 'out.csv').read_text().splitlines()) == 3
    python = os.path.join(VENV, 'bin', 'python')
    code = 'import spacecraft_sim_controller.pd_controller as m; print(m.__file__)'
    out = subprocess.run([python, '-c', code], cwd=tmp_path, env=env, capture_output=True,
                         text=True, check=True).stdout
    assert 'site-packages' in out and 'spacecraft_sim_controller' in out
