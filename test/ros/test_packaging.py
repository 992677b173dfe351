"""The ament_python layout: what `ros2 run` and the ament index need after `make setup`.

`ros2 run PKG EXE` looks up PKG's prefix in the ament index (share/ament_index/
resource_index/packages/PKG under a prefix of AMENT_PREFIX_PATH) and runs
<prefix>/lib/PKG/EXE. We check exactly that, with ament_index_python, on the installed
package in .venv (the setup command installs it).
"""
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
VENV = os.path.join(ROOT, '.venv')
EXECUTABLES = ['simulator', 'recorder', 'pd_controller', 'spacecraft_sim']


def test_package_xml_is_format_3_ament_python():
    root = ET.parse(os.path.join(ROOT, 'package.xml')).getroot()
    assert root.get('format') == '3'
    assert root.findtext('name') == 'spacecraft_sim'
    assert root.find('export/build_type').text == 'ament_python'
    deps = {e.text for e in root.findall('exec_depend')}
    for key in ('rclpy', 'nav_msgs', 'sensor_msgs', 'geometry_msgs', 'std_srvs',
                'rosgraph_msgs', 'diagnostic_msgs', 'visualization_msgs', 'python3-numpy',
                'python3-scipy', 'python3-yaml'):
        assert key in deps


@pytest.mark.skipif(not os.path.isdir(os.path.join(VENV, 'lib', 'spacecraft_sim')),
                    reason='package not installed: run `make setup`')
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
