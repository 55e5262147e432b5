"""docs/multibody.md's generator in quick mode: files, JSON keys, and two physics checks
recomputed from the logs independently of bid_wbc.reproduce.multibody's own measures."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from bid_wbc.reproduce import multibody as mb


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("multibody")
    docs = tmp_path_factory.mktemp("docs")
    results = mb.compare_multibody(out, docs_dir=docs, quick=True, progress=False)
    return out, docs, results


def test_files_and_keys(quick):
    out, docs, results = quick
    assert (out / "multibody.md").is_file() and (out / "multibody.json").is_file()
    page = (docs / "multibody.md").read_text()
    assert page.startswith("# ") and "bid-wbc reproduce --multibody --out" in page
    data = json.loads((out / "multibody.json").read_text())
    assert data["meta"]["quick"] is True
    assert set(data["scenarios"]) == {s.key for s in mb.SCENARIOS}
    for entry in data["scenarios"].values():
        assert {"point_mass", "biped3d"} <= set(entry["runs"])
        for run in entry["runs"].values():
            assert set(mb.REQUIRED_RUN_KEYS) <= set(run)
        assert entry["runs"]["biped3d"]["tilt_max_deg"] is not None
        assert entry["runs"]["point_mass"]["tilt_max_deg"] is None
    assert data["meta"]["figures"]
    for name in data["meta"]["figures"]:
        assert (out / name).stat().st_size > 10_000
        assert (docs / "img" / "multibody" / name).is_file()
        assert f"img/multibody/{name}" in page


def _stances(phase):
    m = np.concatenate(([0], (np.asarray(phase) == 1).astype(int), [0]))
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def test_physics_from_logs():
    """Independent of the module's measures: the biped's measured ground force tracks the
    template's f_leg_des within 10 % RMS of the peak in its stances, and the unprojected point
    mass crosses z_TD within 1 mm of the planned touch-down point (round-off in fact)."""
    spec = mb.SCENARIOS[0]
    ctrls = mb.controllers()
    scenario = spec.build(True)

    biped = mb.run_one("biped3d", ctrls["biped3d"], scenario)
    assert biped.summary["status"] == "ok", biped.summary["reason"]
    log = biped.log
    ratios = []
    for a, b in _stances(log["phase"])[2:]:
        if b >= len(log["t"]) or b - a < 20:
            continue
        a, b = a + 5, b - 5
        des = log["f_leg_des"][a:b]
        err = log["foot_force"][a:b].sum(axis=1) - des
        ratios.append(math.sqrt(np.mean(np.sum(err ** 2, axis=1)))
                      / np.max(np.linalg.norm(des, axis=1)))
    assert len(ratios) >= 3
    assert max(ratios) < 0.10, ratios

    params = ctrls["point_mass_direct"].template
    pm = mb.run_one("point_mass_direct", ctrls["point_mass_direct"], scenario)
    log = pm.log
    z_td, g = params.z_floor + params.touchdown_height, params.gravity
    errors = []
    for a, _ in _stances(log["phase"])[2:]:
        k = a - 1
        p, v = log["com_pos"][k], log["com_vel"][k]
        tau = (v[2] + math.sqrt(v[2] ** 2 + 2 * g * (p[2] - z_td))) / g
        assert 0.0 <= tau <= 1.001e-3  # the crossing lies within the tick before the stance
        errors.append(np.linalg.norm(p[:2] + v[:2] * tau - log["com_td_target"][k, :2]))
    assert len(errors) >= 3
    assert max(errors) < 1e-3, errors
