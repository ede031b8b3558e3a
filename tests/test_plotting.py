"""Figures: one run's plot and the paper-style study figure, and the atomic save."""

import os

import pytest
from matplotlib.figure import Figure

import flexjoint as fj
from flexjoint.analysis import plotting as P
from flexjoint.errors import SimulationDiverged


@pytest.fixture(scope="module")
def short_runs():
    scs = [fj.paper_scenario("a", c, duration=0.01, sample_time=2e-6) for c in ("pd", "dsmc", "sme")]
    return dict(zip(("pd", "dsmc", "sme"), fj.simulate_many(scs, jobs=2)))


def test_plot_result_axes_and_units(short_runs):
    fig = short_runs["dsmc"].plot()
    assert isinstance(fig, Figure)
    axes = fig.get_axes()
    assert len(axes) == 8  # 4 rows x 2 joints
    ylabels = {ax.get_ylabel() for ax in axes}
    assert {"joint torque [N m]", "tracking error [N m]", "current [A]", "voltage [V]"} <= ylabels
    assert any(ax.get_xlabel() == "time [s]" for ax in axes)
    # torque panel of joint 1 holds the reference and the response, with the recorded values
    ax = axes[0]
    labels = [ln.get_label() for ln in ax.get_lines()]
    assert r"reference $\tau_d$" in labels and r"$\tau$" in labels


def test_fig_case_panels_legend_and_failed_run(short_runs):
    runs = dict(short_runs)
    runs["pd"] = SimulationDiverged(0.00123, {}, {})
    fig = P.fig_case(runs, title="test")
    main = [ax for ax in fig.get_axes() if ax.get_title(loc="left")]
    assert [ax.get_title(loc="left") for ax in main] == ["(a) joint 1", "(b) joint 2"]
    for ax in main:
        legend = [t.get_text() for t in ax.get_legend().get_texts()]
        assert "DSMC" in legend and "SME" in legend and r"reference $\tau_d$" in legend
        assert any(s.startswith("PD (failed at t = 0.00123 s") for s in legend)
        assert "[N m]" in ax.get_ylabel()
    assert main[-1].get_xlabel() == "time [s]"


def test_fig_case_clips_a_runaway_response(short_runs):
    res = short_runs["sme"]
    ds = res.dataset.copy(deep=True)
    ds["tau"][:] = ds["tau"].values * 100  # 1000 N m against a 10 N m step
    runs = {"sme": fj.Result(ds, res.scenario), "dsmc": short_runs["dsmc"]}
    fig = P.fig_case(runs)
    ax = fig.get_axes()[0]
    assert ax.get_ylim()[1] <= 2.5 * 10 + 1e-9
    assert "SME (clipped)" in [t.get_text() for t in ax.get_legend().get_texts()]


def test_savefig_atomic_writes_png_and_svg_without_leftovers(tmp_path, short_runs):
    fig = P.fig_case(short_runs)
    for ext, magic in (("png", b"\x89PNG"), ("svg", b"<?xml")):
        p = P.savefig_atomic(fig, tmp_path / f"f.{ext}")
        assert p.read_bytes().startswith(magic)
    assert sorted(os.listdir(tmp_path)) == ["f.png", "f.svg"]


def test_fig_emf_draws_the_voltage_limit(short_runs):
    fig = P.fig_emf(short_runs, joint=2)
    ax = fig.get_axes()[0]
    limit = [ln for ln in ax.get_lines() if "available" in ln.get_label()]
    assert len(limit) == 1 and limit[0].get_ydata()[0] == pytest.approx(160.0)


def test_plot_result_has_a_log_error_panel_per_joint(short_runs):
    """Issue 13: the error panel shows |tau_d - tau| of each joint on a log axis (the data, recomputed here)."""
    import numpy as np

    res = short_runs["dsmc"]
    fig = res.plot()
    err_axes = [ax for ax in fig.get_axes() if ax.get_ylabel() == "tracking error [N m]"]
    assert len(err_axes) == 2 and all(ax.get_yscale() == "log" for ax in err_axes)
    for j, ax in enumerate(err_axes, start=1):
        y = ax.get_lines()[0].get_ydata()
        e = np.abs(res.dataset["tau_ref"].sel(joint=j).values - res.dataset["tau"].sel(joint=j).values)
        np.testing.assert_array_equal(y[e > 0], e[e > 0])
        assert np.all(y > 0)
    assert [ax.get_ylabel() for ax in fig.get_axes()].count("current [A]") == 2  # i_q per joint


def test_fig_error_is_log_scaled_per_joint_with_one_legend_outside(short_runs):
    fig = P.fig_error(short_runs, title="t")
    main = fig.get_axes()
    assert [ax.get_title(loc="left") for ax in main] == ["(a) joint 1", "(b) joint 2"]
    assert all(ax.get_yscale() == "log" and ax.get_legend() is None for ax in main)
    assert len(fig.legends) == 1
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["PD", "DSMC", "SME"]


def test_fig_emf_legend_does_not_cover_the_curves(short_runs):
    """The legend sat inside the axes, over the curves; now it is a figure legend below the axes."""
    fig = P.fig_emf(short_runs, joint=2)
    fig.canvas.draw()
    ax = fig.get_axes()[0]
    assert ax.get_legend() is None and len(fig.legends) == 1
    leg = fig.legends[0].get_window_extent()
    assert leg.y1 <= ax.get_window_extent().y0 + 1  # entirely below the axes


def test_study_titles_all_name_u0():
    from flexjoint.studies import paper

    for stem, (case, k, caption) in paper.FIGURES.items():
        assert "U0 = " in caption, stem
        assert "stiffer supply" not in caption


def test_a_result_of_the_simulation_layer_alone_plots_and_measures(tmp_path):
    """In a fresh interpreter that imports flexjoint.sim (and the presets) only, a run's Result.plot() and
    .metrics() work: they import their views when called, no registry has to be filled by importing
    flexjoint.analysis first (which nothing here does: checked before the calls)."""
    import subprocess
    import sys

    code = "\n".join([
        "import sys",
        "import flexjoint.sim as sim",
        "from flexjoint.config.presets import paper_scenario",
        "res = sim.simulate(paper_scenario('a', 'dsmc', duration=0.002, t_steady=0.001))",
        "assert 'flexjoint.analysis' not in sys.modules, 'the simulation layer loaded analysis'",
        "assert 'matplotlib' not in sys.modules, 'the simulation layer loaded matplotlib'",
        "fig = res.plot()",
        "m = res.metrics()",
        "print(type(fig).__name__, len(fig.get_axes()), list(m['joint']), m['rms_error'].notna().all())",
    ])
    env = dict(os.environ, MPLBACKEND="Agg")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["Figure", "8", "[1,", "2]", "True"]


def test_a_pwm_drive_is_labelled_with_its_inverters_carrier():
    """The study figures name a PWM drive with the carrier frequency of its joint's inverter (which owns it)."""
    from flexjoint.analysis.plotting import fig_case

    sc = fj.paper_scenario("a", "foc", duration=0.002, t_steady=0.0)
    joints = [dict(j.model_dump(), inverter=dict(j.inverter.model_dump(), f_pwm=10000.0)) for j in sc.plant.joints]
    res = fj.simulate(sc.with_updates(plant=dict(joints=joints)))
    labels = [t.get_text() for ax in fig_case({"foc": res}).axes for t in (ax.get_legend().get_texts()
                                                                           if ax.get_legend() else [])]
    assert any("(10 kHz)" in lab for lab in labels), labels


def test_a_run_of_seven_joints_is_plotted_as_a_grid(tmp_path):
    """Result.plot() of a 7-joint run was one row of 28 panels, 3 850 x 1 000 px; it is two rows of four joints."""
    links = "".join(f'<link name="l{i}"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" '
                    f'iyz="0" izz="0.1"/></inertial></link>' for i in range(1, 8))
    joints = "".join(f'<joint name="j{i}" type="revolute"><parent link="l{i - 1 if i > 1 else 0}"/><child '
                     f'link="l{i}"/><origin xyz="0 0 0.1"/><axis xyz="0 {i % 2} {1 - i % 2}"/><limit effort="10" '
                     f'velocity="2"/></joint>' for i in range(1, 8))
    p = tmp_path / "seven.urdf"
    p.write_text(f'<robot name="seven"><link name="l0"/>{links}{joints}</robot>')
    arm = fj.Arm.from_urdf(p)
    sc = fj.Scenario(plant=fj.Plant(arm=arm, joints=[fj.Joint() for _ in range(7)]),
                     controllers=[fj.DSMC() for _ in range(7)], references=[fj.Step(amplitude=1.0)] * 7,
                     settings=fj.Settings(duration=1e-3, t_steady=0.0))
    fig = fj.simulate(sc).plot()
    w, h = fig.get_size_inches()
    assert w / h < 1.5  # a grid, not a strip (it was 38.5 x 10 in)
    shown = [ax for ax in fig.axes if ax.get_visible()]
    assert len(shown) == 28
    titles = [ax.get_title() for ax in shown if ax.get_title()]
    assert len(titles) == 7 and titles[0].startswith("joint 1") and titles[-1].startswith("joint 7")
    rows = sorted({round(ax.get_position().y1, 2) for ax in shown if ax.get_title()})
    assert len(rows) == 2  # joints 1-4 above, 5-7 below
    fig.savefig(tmp_path / "seven.png")
