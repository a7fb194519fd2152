"""docker/ cannot drift from the packages unseen (there is no Docker engine here: these tests read the
files). Every third-party module imported under src/ must be installed by the image: the image runs
scripts/setup.sh, which installs requirements.txt pinned by constraints.txt with dependencies, so the
module's distribution must be in the closure of requirements.txt over the installed distributions'
own requirements, and pinned. The Dockerfile must build on the venv's Python, copy what setup.sh
reads, and install nothing beside it; compose must run installed executables only, and leave the
autostarting driver's lifecycle alone."""
import ast
import importlib.metadata as md
import os
import re
import shlex
import sys
from pathlib import Path

import pytest
import yaml
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[2]
DOCKERFILE = ROOT / 'docker' / 'Dockerfile'
COMPOSE = ROOT / 'docker' / 'compose.yaml'
SETUP = ROOT / 'scripts' / 'setup.sh'
# for full ROS 2 installs only: `ros2 launch` files (launch, launch_ros are not on PyPI; see the files)
NOT_IN_IMAGE = ('launch',)


def _requirements(path: Path):
    for line in path.read_text().splitlines():
        line = line.split('#', 1)[0].strip()
        if line:
            yield Requirement(line)


def _pins():
    return {canonicalize_name(r.name): str(r.specifier) for r in _requirements(ROOT / 'constraints.txt')}


def installed_closure() -> dict:
    """canonical name -> why it is in the image (the requirement chain from requirements.txt)."""
    found, todo = {}, [(r, 'requirements.txt') for r in _requirements(ROOT / 'requirements.txt')]
    while todo:
        req, why = todo.pop()
        name = canonicalize_name(req.name)
        extras = set(req.extras)
        if name in found and not extras:
            continue
        found.setdefault(name, why)
        try:
            requires = md.distribution(req.name).requires or []
        except md.PackageNotFoundError:
            continue  # not installed here: test_every_requirement_is_pinned names it
        for text in requires:
            sub = Requirement(text)
            if sub.marker is None or any(sub.marker.evaluate({'extra': e}) for e in (extras or {''})):
                todo.append((sub, f'{why} -> {req.name}'))
    return found


def src_imports():
    """top-level module -> first file importing it, for every module not of the standard library nor ours."""
    found = {}
    for path in sorted(ROOT.glob('src/**/*.py')):
        if any(part in NOT_IN_IMAGE for part in path.relative_to(ROOT / 'src').parts):
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module else []
            for name in names:
                top = name.split('.')[0]
                if top not in sys.stdlib_module_names and not top.startswith('kite_'):
                    found.setdefault(top, str(path.relative_to(ROOT)))
    return found


def test_every_module_the_packages_import_is_installed_by_the_image():
    closure, pins = installed_closure(), _pins()
    providers = md.packages_distributions()
    missing = []
    for module, where in sorted(src_imports().items()):
        dists = {canonicalize_name(d) for d in providers.get(module, [])}
        if not dists:
            missing.append(f'{module} (imported by {where}): no installed distribution provides it')
        elif not dists & set(closure):
            missing.append(f'{module} (imported by {where}): {sorted(dists)} not reached from requirements.txt')
        elif not dists & set(pins):
            missing.append(f'{module} (imported by {where}): {sorted(dists)} not pinned in constraints.txt')
    assert not missing, 'the image would lack:\n' + '\n'.join(missing)


def test_every_requirement_is_pinned_and_installed_here():
    pins = _pins()
    unpinned = sorted(n for n in installed_closure() if n not in pins)
    assert not unpinned, f'in the image but not pinned by constraints.txt (make lock): {unpinned}'
    drift = []
    for name, spec in pins.items():
        try:
            version = md.version(name)
        except md.PackageNotFoundError:
            continue  # pinned for another platform or extra
        if spec.startswith('==') and spec[2:] != version:
            drift.append(f'{name}: constraints.txt {spec[2:]}, the venv {version}')
    assert not drift, 'constraints.txt is not what the venv holds:\n' + '\n'.join(drift)


def _instructions():
    text = DOCKERFILE.read_text().replace('\\\n', ' ')
    for line in text.splitlines():
        line = line.strip()
        if line and not line.startswith('#'):
            word, _, rest = line.partition(' ')
            yield word.upper(), rest.strip()


def test_the_dockerfile_builds_with_setup_sh_on_the_venvs_python():
    steps = list(_instructions())
    (base,) = [rest for word, rest in steps if word == 'FROM']
    m = re.fullmatch(r'python:(\d+\.\d+)[\w.-]*-bookworm', base)
    assert m, f"FROM {base}: expected python:X.Y-...-bookworm (Debian 12, what setup.sh sets up)"
    assert m.group(1) == f'{sys.version_info.major}.{sys.version_info.minor}', (base, sys.version_info)
    runs = ' && '.join(rest for word, rest in steps if word == 'RUN')
    assert './scripts/setup.sh' in runs, runs
    copied = {src.rstrip('/') for word, rest in steps if word == 'COPY' for src in shlex.split(rest)[:-1]}
    for needed in ('requirements.txt', 'constraints.txt', 'scripts', 'src', 'env.sh', 'bin', 'docker/entrypoint.sh'):
        assert needed in copied, f'the Dockerfile does not COPY {needed} (setup.sh or the entry point reads it)'
    assert '--no-deps' not in runs and not re.search(r'\bpython3-[a-z]', runs), \
        'the image installs Python packages beside setup.sh: ' + runs
    assert 'source /ws/env.sh' in (ROOT / 'docker' / 'entrypoint.sh').read_text()
    assert os.access(ROOT / 'docker' / 'entrypoint.sh', os.X_OK)


def test_setup_sh_installs_the_pins_with_their_dependencies():
    pip = [line for line in SETUP.read_text().splitlines() if 'pip install' in line]
    assert pip and all('-r requirements.txt' in line and '-c constraints.txt' in line for line in pip), pip
    assert not any('--no-deps' in line for line in pip), pip


def _services():
    with open(COMPOSE, encoding='utf-8') as f:
        return yaml.safe_load(f)['services']


@pytest.mark.parametrize('name', sorted(_services()))
def test_compose_runs_installed_executables(name):
    from ament_index_python.packages import get_package_prefix
    argv = shlex.split(_services()[name]['command'])
    assert argv[0] == 'kite' and argv[1] in ('run', 'up'), argv
    if argv[1] == 'run':
        package, executable = argv[2], argv[3]
        path = Path(get_package_prefix(package)) / 'lib' / package / executable
        assert path.exists(), f'{name}: {package} has no executable {executable} ({path})'
    else:
        profile = argv[argv.index('--profile') + 1]
        assert (ROOT / 'src' / 'kite_control' / 'config' / 'profiles' / f'{profile}.yaml').exists(), profile


def test_compose_leaves_the_autostarting_driver_alone():
    services = _services()
    driver = services['winch_driver']['command']
    assert 'autostart:=false' not in driver, 'the driver must autostart when nothing else configures it'
    for name, service in services.items():
        command = service['command']
        assert not re.search(r'lifecycle|change_state|configure', command), \
            f'{name} drives the lifecycle of a driver that configures itself: {command}'
