"""What `bid-wbc run --out/--html` and `bid-wbc view --html` write, as documented in docs/log.md."""
from __future__ import annotations

import json
import re

import numpy as np

from bid_wbc.cli import main
from bid_wbc.log import LOG_FIELDS

DOCUMENTED = {  # docs/log.md: key -> per-row shape
    "t": (), "com_pos": (3,), "com_vel": (3,), "phase": (), "stance_leg": (), "t_stance": (),
    "foot_pos": (2, 3), "f_leg": (3,), "f_leg_des": (3,), "f_ext": (3,), "foot_targets": (2, 3),
    "target_legs": (2,), "joystick_pos": (2,), "joystick_yaw": (), "cmd_vel": (2,),
    "cmd_yaw_rate": (), "qp_status": (), "qp_iterations": (), "qp_active": (), "f_contact": (3,),
    "com_td_target": (3,),
}
SUMMARY_KEYS = {"status", "reason", "duration", "ticks", "dt", "mean_speed", "steps", "distance",
                "max_leg_force", "max_leg_length", "controller", "scenario", "options",
                "wall_time_s", "qp_fallbacks", "versions"}


def test_run_out_writes_the_documented_log_and_summary(tmp_path):
    out = tmp_path / "out"
    argv = ["run", "--speed", "1.5,0", "--yaw-rate", "0.3", "--duration", "3", "--dt", "0.002",
            "--push", "0,40,0@1:1.5", "--out", str(out)]
    assert main(argv) == 0
    with np.load(out / "log.npz") as data:
        log = {k: data[k] for k in data.files}
    assert set(log) == set(DOCUMENTED) == set(LOG_FIELDS)
    for key, shape in DOCUMENTED.items():
        assert log[key].shape == (1500,) + shape, key
        assert np.all(np.isfinite(log[key])), key
    np.testing.assert_allclose(log["t"], np.arange(1500) * 0.002)
    assert np.all(log["cmd_vel"] == [1.5, 0.0]) and np.all(log["cmd_yaw_rate"] == 0.3)
    pushed = (log["t"] >= 1.0) & (log["t"] < 1.5)
    assert np.all(log["f_ext"][pushed] == [0.0, 40.0, 0.0]) and not np.any(log["f_ext"][~pushed])
    summary = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(summary)
    assert summary["status"] == "ok" and summary["ticks"] == 1500 and summary["duration"] == 3.0
    speed = np.linalg.norm(log["com_vel"][:, :2], axis=1).mean()
    assert abs(summary["mean_speed"] - speed) < 1e-12
    import mujoco
    import pinocchio
    import proxsuite

    import bid_wbc
    # the versions the libraries themselves report
    assert summary["versions"]["numpy"] == np.__version__
    assert summary["versions"]["mujoco"] == mujoco.__version__
    assert summary["versions"]["pin"] == pinocchio.__version__
    assert summary["versions"]["proxsuite"] == proxsuite.__version__
    assert summary["versions"]["bid-wbc"] == bid_wbc.__version__


def test_html_from_run_and_from_a_saved_log(tmp_path, capsys):
    out = tmp_path / "out"
    html = tmp_path / "run.html"
    assert main(["run", "--speed", "1,0", "--duration", "2", "--out", str(out), "--html", str(html)]) == 0
    replayed = tmp_path / "replay.html"
    assert main(["view", str(out / "log.npz"), "--html", str(replayed)]) == 0
    for page in (html, replayed):
        text = page.read_text()
        assert len(text) > 100_000
        assert not re.search(r"""(src|href)\s*=\s*["']?https?://""", text)
    assert "wrote" in capsys.readouterr().out
