"""rlpf.plot and `rlpf plot CHECKPOINT`: figures of a user's own run, from what RLPF exposes."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib.image
import numpy as np
import pytest
from matplotlib.patches import StepPatch

import rlpf
import rlpf.plot
from rlpf.__main__ import main
from rlpf.problems import himmelblau


def _run(**options: Any) -> rlpf.RLPF:
    opt = rlpf.RLPF([(-6, 6), (-6, 6)], seed=0, **options)
    for _ in range(50):
        thetas = opt.ask(20)
        rewards = himmelblau(thetas)
        opt.tell(thetas, rewards if opt.maximize else -rewards)
    return opt


def test_rewards_best_so_far() -> None:
    for maximize in (True, False):
        opt = _run(maximize=maximize)
        ax = rlpf.plot.rewards(opt)
        (line,) = ax.get_lines()
        rewards = opt.rewards
        best = np.maximum.accumulate(rewards) if maximize else np.minimum.accumulate(rewards)
        np.testing.assert_array_equal(line.get_ydata(), best)
        np.testing.assert_array_equal(np.asarray(ax.collections[0].get_offsets())[:, 1], rewards)
        assert ax.get_ylabel() == ("reward" if maximize else "cost")
        # the scale shows the best 95% of the trials and the best so far at its end
        low, high = ax.get_ylim()
        if maximize:
            assert low <= np.percentile(rewards, 5) and best[-1] <= high
        else:
            assert low <= best[-1] and np.percentile(rewards, 95) <= high


def test_particles_mark_the_best_modes() -> None:
    opt = _run()
    ax = rlpf.plot.particles(opt, (1, 0), names=["x", "y"], modes=4)
    points, marks = ax.collections
    assert len(np.asarray(points.get_offsets())) == len(opt)
    expected = np.array([m.theta[[1, 0]] for m in opt.modes()[:4]])
    np.testing.assert_allclose(np.asarray(marks.get_offsets()), expected)
    assert ax.get_xlabel() == "y" and ax.get_ylabel() == "x"
    assert [t.get_text() for t in ax.texts] == ["1", "2", "3", "4"]
    assert ax.get_xlim() == (-6.0, 6.0)
    with pytest.raises(ValueError, match="dims"):
        rlpf.plot.particles(opt, (0, 0))
    with pytest.raises(ValueError, match="names"):
        rlpf.plot.particles(opt, names=["x"])


def test_one_dimension_against_the_reward() -> None:
    from rlpf.problems import paper_1d

    opt = rlpf.RLPF([(0.0, 5.0)], seed=1)
    for _ in range(200):
        t = opt.ask()
        opt.tell(t, paper_1d(t))
    ax = rlpf.plot.particles(opt)
    assert ax.get_ylabel() == "reward"


def test_scales() -> None:
    opt = _run(search="particles")
    ax = rlpf.plot.scales(opt)
    np.testing.assert_array_equal(np.asarray(ax.collections[0].get_offsets())[:, 1], opt.scales)
    assert ax.get_yscale() == "log"
    flat = rlpf.plot.scales(_run(noise_scale="global"))
    assert "global" in flat.texts[0].get_text()


def test_lineage_step_sizes_over_the_trials() -> None:
    opt = _run()
    ax = rlpf.plot.scales(opt)
    (line,) = ax.get_lines()
    history = opt.history
    drawn = history["sigma"] > 0
    np.testing.assert_array_equal(line.get_ydata(), history["sigma"][drawn])
    # each point at the last trial of its bin
    np.testing.assert_array_equal(line.get_xdata(), np.cumsum(history["asked"])[drawn])
    assert ax.get_yscale() == "log" and ax.get_xlabel().startswith("trial")
    lineages = opt.lineages
    assert lineages is not None and f"{lineages['founded']} lineages" in ax.get_title()
    # before any lineage draw: said so
    fresh = rlpf.RLPF([(-6, 6), (-6, 6)], seed=0)
    fresh.ask(5)
    assert "no draw" in rlpf.plot.scales(fresh).texts[0].get_text()


def test_exploration_share_over_the_trials() -> None:
    for options in ({}, {"search": "particles"}, {"variant": "sir", "capacity": 200}):
        opt = _run(**options)
        ax = rlpf.plot.explorations(opt)
        (steps,) = ax.patches
        assert isinstance(steps, StepPatch)
        history = opt.history
        share = history["explored"] / history["asked"]
        values, edges, _ = steps.get_data()
        np.testing.assert_array_equal(values, share)
        assert edges[0] == 0.5 and edges[-1] == opt.trials + 0.5
        assert f"of {opt.trials} asks explored" in ax.get_title()
        # the initial phase explores every ask, later bins far fewer
        assert share[0] == 1.0 and share[-1] < 0.5
    assert "no ask" in rlpf.plot.explorations(rlpf.RLPF([(0, 1)])).texts[0].get_text()


def test_cli_plots_a_checkpoint(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    checkpoint = tmp_path / "run.rlpf"
    _run().save(checkpoint)
    out = tmp_path / "plots"
    assert main(["plot", str(checkpoint), "--out", str(out), "--dims", "1", "0"]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["explorations.png", "particles.png", "rewards.png", "scales.png"]
    for name in names:
        image = matplotlib.image.imread(out / name)
        assert image.shape[:2] == (576, 768)  # 6.4 x 4.8 in at 120 dpi
        assert image[..., :3].std() > 0.05  # something is drawn
    assert capsys.readouterr().out.count("wrote ") == 4
