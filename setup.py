"""ament_python package spacecraft_sim (simulator, recorder, offline command) + controller."""
import glob
import os

from setuptools import find_packages, setup

PACKAGE = 'spacecraft_sim'
# the PD controller's code is in controller/; it installs under a name of its own, since a
# top-level package called `controller` would collide with any other one
CONTROLLER = 'spacecraft_sim_controller'

# name -> module:function; one table serves console scripts and the ros2-run launchers.
EXECUTABLES = {
    'simulator': 'spacecraft_sim.ros.simulator_node:main',
    'recorder': 'spacecraft_sim.ros.recorder_node:main',
    'pd_controller': CONTROLLER + '.pd_controller:main',
    'spacecraft_sim': 'spacecraft_sim.cli:main',
}

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=[PACKAGE, PACKAGE + '.*']) + [CONTROLLER],
    package_dir={CONTROLLER: 'controller'},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', sorted(glob.glob('config/*.yaml'))),
        # `pip install .` puts console scripts in <prefix>/bin, where `ros2 run` does not look;
        # these launchers give every executable a home under <prefix>/lib/spacecraft_sim/.
        ('lib/' + PACKAGE, sorted(os.path.join('scripts', n) for n in EXECUTABLES)),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='spacecraft_sim maintainers',
    maintainer_email='maintainers@spacecraft-sim.invalid',
    description='Planar rigid-flexible spacecraft deployment simulator for ROS 2',
    license='Apache-2.0',
    entry_points={'console_scripts': [f'{n} = {t}' for n, t in EXECUTABLES.items()]},
)
