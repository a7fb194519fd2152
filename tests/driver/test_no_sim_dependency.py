"""The field driver does not depend on the simulator: kite_winch_driver names kite_sim nowhere (code or
package.xml), colcon's dependency graph leaves it out, and the driver's modules import and its own unit tests
pass with kite_sim made unimportable."""
import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
DRIVER = ROOT / 'src' / 'kite_winch_driver'
# kite_sim hidden from the interpreter: any import of it fails as if it were not installed
BLOCK = ("import sys\n"
         "class _NoSim:\n"
         "    def find_spec(self, name, path=None, target=None):\n"
         "        if name == 'kite_sim' or name.startswith('kite_sim.'):\n"
         "            raise ModuleNotFoundError(f'No module named {name!r} (blocked by the test)')\n"
         "sys.meta_path.insert(0, _NoSim())\n")
OWN_TESTS = ['test_safety.py', 'test_conversions.py', 'test_driver_params.py', 'test_phidget_backend.py',
             'test_limit_guard.py', 'test_field_units.py', 'test_field_core.py', 'test_hardware_failsafe.py']


def test_no_source_file_or_manifest_names_kite_sim():
    hits = [str(p.relative_to(ROOT)) for p in DRIVER.rglob('*') if p.is_file() and p.suffix in ('.py', '.xml', '.cfg')
            and 'kite_sim' in p.read_text()]
    assert hits == []


def test_colcon_dependency_graph_leaves_the_simulator_out(tmp_path):
    out = subprocess.run(['colcon', '--log-base', str(tmp_path), 'list', '--names-only', '--base-paths',
                          str(ROOT / 'src'),
                          '--packages-up-to', 'kite_winch_driver'], capture_output=True, text=True, check=True)
    names = set(out.stdout.split())
    assert 'kite_winch_driver' in names and 'kite_model' in names and 'kite_sim' not in names, names


def _blocked_env(tmp_path):
    (tmp_path / 'sitecustomize.py').write_text(BLOCK)
    return dict(os.environ, PYTHONPATH=f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")


def test_every_driver_module_imports_without_kite_sim(tmp_path):
    mods = sorted('.'.join(p.relative_to(DRIVER).with_suffix('').parts)
                  for p in DRIVER.rglob('kite_winch_driver/**/*.py'))
    code = 'import importlib\n'
    code += ''.join(f'importlib.import_module({m!r})\n' for m in mods if not m.endswith('__init__'))
    code += "try:\n    import kite_sim\nexcept ModuleNotFoundError:\n    print('kite_sim hidden')\n"
    r = subprocess.run([sys.executable, '-c', code], env=_blocked_env(tmp_path), capture_output=True, text=True)
    assert r.returncode == 0 and 'kite_sim hidden' in r.stdout, r.stderr


@pytest.mark.parametrize('test_file', OWN_TESTS)
def test_the_drivers_own_tests_pass_without_kite_sim(tmp_path, test_file):
    r = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider', '-m', 'not integration',
                        str(ROOT / 'tests' / 'driver' / test_file)], cwd=str(ROOT / 'tests'),
                       env=_blocked_env(tmp_path), capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
