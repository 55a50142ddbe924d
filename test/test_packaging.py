"""Build the package with colcon into a temp dir and check the ament_python install layout.

Also emulates what ``ros2 run roll_predictor roll_predictor_node`` does to find the executable.
"""

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PKG = 'roll_predictor'
EXECUTABLES = ['roll_predictor_node', 'roll-predictor']
EXEC_DEPENDS = [
    'rclpy', 'std_msgs', 'sensor_msgs', 'geometry_msgs', 'nav_msgs', 'diagnostic_msgs',
    'rosgraph_msgs', 'python3-numpy', 'python3-scipy', 'python3-yaml', 'python3-matplotlib',
]

pytestmark = pytest.mark.packaging


def test_build_leaves_repo_clean(install_dir):
    for name in ('build', 'install', 'log'):
        assert not (REPO / name).exists(), f'colcon wrote {name}/ into the repo'


def test_executables_installed(install_dir):
    for exe in EXECUTABLES:
        path = install_dir / 'lib' / PKG / exe
        assert path.is_file(), f'{path} missing'
        assert os.access(path, os.X_OK), f'{path} not executable'
        shebang = path.read_text().splitlines()[0]
        assert shebang.startswith('#!'), shebang
        interpreter = shebang[2:].split()[0]
        assert Path(interpreter).exists(), f'{exe}: interpreter {interpreter} missing'


def test_share_files_installed(install_dir):
    share = install_dir / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / PKG).is_file()
    assert (share / PKG / 'package.xml').is_file()
    for sub, pattern in (('config', '*.yaml'), ('launch', '*.launch.py')):
        for src in sorted((REPO / sub).glob(pattern)):
            assert (share / PKG / sub / src.name).is_file(), f'{sub}/{src.name} not installed'


def test_python_package_installed(install_dir):
    site = list(install_dir.glob('lib/python3*/site-packages'))
    assert site, 'no site-packages in the install prefix'
    assert (site[0] / PKG / '__init__.py').is_file()
    assert not (site[0] / 'test').exists(), 'test/ must not be installed as a package'


def _ros2_run_lookup(package, executable, ament_prefix_path):
    """Resolve an executable the way ``ros2 run`` does (ament index + lib/<package>/)."""
    for prefix in ament_prefix_path.split(os.pathsep):
        if not prefix:
            continue
        marker = Path(prefix, 'share', 'ament_index', 'resource_index', 'packages', package)
        if marker.is_file():
            candidate = Path(prefix, 'lib', package, executable)
            if candidate.is_file() and os.access(candidate, os.X_OK):
                return candidate
            return None
    return None


def test_ros2_run_lookup(install_dir, monkeypatch):
    venv = Path(sys.prefix)
    ament_prefix_path = os.pathsep.join([str(install_dir), str(venv)])
    for exe in EXECUTABLES:
        found = _ros2_run_lookup(PKG, exe, ament_prefix_path)
        assert found == install_dir / 'lib' / PKG / exe

    # The same through ament_index_python (what ros2cli itself uses), if available.
    ament_index_python = pytest.importorskip('ament_index_python')
    monkeypatch.setenv('AMENT_PREFIX_PATH', ament_prefix_path)
    assert ament_index_python.get_package_prefix(PKG) == str(install_dir)
    share = ament_index_python.get_package_share_directory(PKG)
    assert Path(share) == install_dir / 'share' / PKG
    # The ROS message packages of the wheels are found in the venv prefix.
    assert ament_index_python.get_package_prefix('std_msgs') == str(venv)


def test_installed_package_importable(install_dir):
    site = next(install_dir.glob('lib/python3*/site-packages'))
    env = dict(os.environ, PYTHONPATH=str(site))
    proc = subprocess.run(
        [sys.executable, '-c', f'import {PKG}; print({PKG}.__file__)'],
        cwd=install_dir, env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert Path(proc.stdout.strip().splitlines()[-1]).is_relative_to(install_dir)


def test_package_xml():
    root = ET.parse(REPO / 'package.xml').getroot()
    assert root.tag == 'package' and root.get('format') == '3'
    assert root.findtext('name') == PKG
    assert root.findtext('license') == 'Apache-2.0'
    exec_depends = {e.text for e in root.findall('exec_depend')}
    missing = [d for d in EXEC_DEPENDS if d not in exec_depends]
    assert not missing, f'package.xml lacks exec_depend {missing}'
    assert any('filterpy' in d for d in exec_depends)
    assert root.findtext('export/build_type') == 'ament_python'

    # Also validate it the way colcon/rosdep do, when catkin_pkg is there (it comes with colcon).
    catkin_pkg_package = pytest.importorskip('catkin_pkg.package')
    pkg = catkin_pkg_package.parse_package(REPO / 'package.xml')
    pkg.validate()
    assert pkg.version == '0.1.0'


def test_setup_py_version_matches_package_xml():
    root = ET.parse(REPO / 'package.xml').getroot()
    text = (REPO / 'setup.py').read_text()
    assert f"version='{root.findtext('version')}'" in text
