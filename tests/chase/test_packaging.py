"""chase installs as one namespace beside a user's own code: the wheel, the front door, a user's folder."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
import tomllib

import chase
from tests.support import ROOT

README = (ROOT / "README.md").read_text()


def test_the_wheel_ships_only_the_chase_namespace(tmp_path):
    # A copy of the sources, since setuptools builds in the source tree (build/, *.egg-info).
    source = tmp_path / "src"
    top = {".git", "build", "dist", "out", "report", "v", "venv", ".pytest_cache"}
    shutil.copytree(ROOT, source, ignore=lambda folder, names: [
        n for n in names if n == "__pycache__" or n.endswith(".egg-info") or (Path(folder) == ROOT and n in top)])
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(source), "--no-deps", "-q", "-w", str(tmp_path)],
                   check=True, capture_output=True, text=True)
    (wheel,) = tmp_path.glob("chase_uav-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"chase"}
    shipped = set(names)
    for needed in ("chase/py.typed", "chase/scenarios/data/ch5-evasive.toml", "chase/models/fixed_wing.py",
                   "chase/ocp/nlp/backend.py", "chase/solvers/sampling.py", "chase/scenarios/cli/main.py"):
        assert needed in shipped
    # Every package of the tree is listed in pyproject.toml (a forgotten one would not ship).
    modules = {n[:-3].replace("/", ".") for n in names if n.endswith(".py")}
    for folder, package in (("models", "chase.models"), ("ocp", "chase.ocp"), ("solvers", "chase.solvers"),
                            ("scenarios", "chase.scenarios"), ("chase", "chase")):
        for path in (ROOT / folder).rglob("*.py"):
            rel = path.relative_to(ROOT / folder).with_suffix("")
            assert ".".join([package, *rel.parts]) in modules, path
    meta = next(n for n in names if n.endswith(".dist-info/METADATA"))
    text = zipfile.ZipFile(wheel).read(meta).decode()
    assert "Name: chase-uav" in text and f"Version: {chase.__version__}" in text


def test_version_is_one_number_everywhere():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert "version" in project["dynamic"]
    out = subprocess.run([sys.executable, "-m", "chase", "--version"], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == f"chase {chase.__version__}"
    assert f"## [{chase.__version__}]" in (ROOT / "CHANGELOG.md").read_text()
    assert f"version: {chase.__version__}" in (ROOT / "CITATION.cff").read_text()


def test_import_chase_is_cheap_and_offers_its_names():
    code = ("import sys, chase; assert 'casadi' not in sys.modules and 'matplotlib' not in sys.modules; "
            "[getattr(chase, n) for n in chase.__all__]; print(len(chase.__all__))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert int(out.stdout) == len(chase.__all__) > 30
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        chase.nope  # noqa: B018


def test_loading_every_scenario_file_needs_neither_casadi_nor_matplotlib():
    code = ("import sys\nfrom chase.scenarios.config.scenario import load_scenario, scenario_names\n"
            "for name, _ in scenario_names(): load_scenario(name)\n"
            "print(sorted(m for m in ('casadi', 'matplotlib', 'osqp', 'scipy') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


@pytest.fixture
def user_folder(tmp_path: Path) -> Path:
    """A user's project with its own top-level ``models`` and ``scenarios`` packages."""
    for package in ("models", "scenarios", "ocp", "solvers"):
        (tmp_path / package).mkdir()
        (tmp_path / package / "__init__.py").write_text(f"OWNER = 'user'\nNAME = {package!r}\n")
    return tmp_path


def _python(code: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env, capture_output=True, text=True)


def test_a_users_own_models_package_stays_theirs(user_folder):
    code = ("import models, scenarios, ocp, solvers\n"
            "assert {models.OWNER, scenarios.OWNER, ocp.OWNER, solvers.OWNER} == {'user'}\n"
            "import chase\n"
            "from chase.scenarios.config.scenario import load_scenario\n"
            "s = load_scenario('ch5-evasive', quick=True)\n"
            "import models as again\n"
            "assert again.OWNER == 'user' and chase.FixedWing.__module__ == 'chase.models.fixed_wing'\n"
            "print(s.name)")
    out = _python(code, user_folder)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ch5-evasive"


def test_the_readme_and_chase_run_work_from_a_users_folder(user_folder):
    examples = re.findall(r"```python\n(.*?)```", README, flags=re.S)
    cheap = [code for code in examples if "chase.compare(" not in code]
    code = "import models\nassert models.OWNER == 'user'\n" + "\n".join(
        f"exec(compile({c!r}, 'README example', 'exec'), {{'__name__': '__readme__'}})" for c in cheap)
    out = _python(code, user_folder)
    assert out.returncode == 0, out.stderr
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    run = subprocess.run([sys.executable, "-m", "chase", "run", "ch5-evasive", "--quick", "--set", "duration=20.0",
                          "--out", "mine"],
                         cwd=user_folder, env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert (user_folder / "mine" / "metrics.json").is_file()
    assert (user_folder / "models" / "__init__.py").read_text().startswith("OWNER = 'user'")
