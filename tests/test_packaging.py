"""robots/, controllers/ and scenarios are found from an installed wheel, not only a checkout."""
from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_wheel_ships_and_finds_the_data(tmp_path):
    wheel_dir = tmp_path / "wheel"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
                    "-w", str(wheel_dir), str(ROOT)], check=True, capture_output=True, timeout=300)
    wheel = next(wheel_dir.glob("bid_wbc-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    for shipped in ["controllers/paper.toml", "robots/point_mass_biped/robot.toml",
                    "robots/point_mass_biped/robot.urdf", "examples/scenarios/default.toml"]:
        assert any(n.endswith("share/bid-wbc/" + shipped) for n in names), shipped
    # every subpackage of the code is in the wheel (include = ["bid_wbc*"] in pyproject.toml)
    packages = sorted(init.parent.relative_to(ROOT).as_posix()
                      for init in (ROOT / "bid_wbc").rglob("__init__.py"))
    for package in packages:
        assert f"{package}/__init__.py" in names, package
    # install it into a fresh venv with that venv's own pip (never the running environment's,
    # which would uninstall the developer's editable install); no dependencies are needed: the
    # resource lookup uses only the standard library
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "-q", "--no-deps",
                    "--no-index", str(wheel)], check=True, capture_output=True, timeout=300)
    probe = ("from bid_wbc.resources import resolve, data_dir;"
             "print(resolve('controllers', 'paper')); print(resolve('robots', 'point_mass_biped'));"
             "print(resolve('scenarios', 'default')); print(data_dir('robots'))")
    out = subprocess.run([str(venv / "bin" / "python"), "-c", probe], cwd=tmp_path, check=True,
                         capture_output=True, text=True, env={}).stdout.split()
    assert len(out) == 4
    for line in out:
        assert line.startswith(str(venv)), line  # found in the install, not in the checkout
