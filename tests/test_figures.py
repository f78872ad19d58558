"""Figures (paper Figs. 2–10), the movie, and the report over small real runs."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from matplotlib.colors import to_rgb, to_rgba

from powdercloud import figures as F
from powdercloud.analysis import angle, heads
from powdercloud.analysis.record import json_ready
from powdercloud.analysis.results import read_analysis
from powdercloud.analysis.stats import gaussian_fit, linear_fit
from powdercloud.figures import kit
from powdercloud.figures.curves import Scatter, Widths
from powdercloud.figures.kit import Curve, Snapshot


def written(stem):
    """Both files exist and are not empty."""
    for ext in (".png", ".pdf"):
        f = stem.with_name(stem.name + ext)
        assert f.exists() and f.stat().st_size > 1000, f
    return True


@pytest.fixture(scope="module")
def patch():
    rng = np.random.default_rng(0)
    xs, ys = np.meshgrid(np.arange(12) * 2.1, np.arange(10) * 2.1)
    pos = np.column_stack([xs.ravel(), ys.ravel()]) + rng.uniform(-0.05, 0.05, size=(120, 2))
    radii = rng.uniform(0.95, 1.05, size=120)
    vel = np.column_stack([1.0 + 0.1 * rng.normal(size=120), 0.1 * rng.normal(size=120)])
    return pos, radii, vel


def test_fig2_induced_field(tmp_path):
    F.fig2_induced_field(tmp_path / "f2", grid=9)
    assert written(tmp_path / "f2")


def test_fig3_setups(tmp_path, patch):
    pos, radii, _ = patch
    xz = pos.copy()
    xz[:, 1] += 1.0
    F.fig3_setups(
        [Snapshot(pos, radii, plane="xy", title="circle"), Snapshot(xz, radii, plane="xz", title="triangle", a_p=5e-3)], tmp_path / "f3", a_p=1e-3
    )
    assert written(tmp_path / "f3")


@pytest.mark.slow
def test_snapshots_with_heads(tmp_path, patch):
    pos, radii, vel = patch
    det = heads.find_heads(pos)
    snaps = [Snapshot(pos + [5.0 * k, 0.0], radii, 1e-3 * k, head=det.in_head) for k in range(3)]
    F.fig4_circle(snaps, tmp_path / "f4", a_p=5e-3)
    F.fig6_rectangle(snaps, tmp_path / "f6", behind=15.0)
    xz = pos + [0.0, 1.0]
    tri = [Snapshot(xz, radii, 0.0, plane="xz"), Snapshot(xz, radii, 2e-3, velocities=vel, v_f=1.0, plane="xz")]
    F.fig7_triangle(tri, tmp_path / "f7", a_p=5e-3)
    for name in ("f4", "f6", "f7"):
        assert written(tmp_path / name)
    shades = F.shade_by_front(vel, 1.0)
    assert all(c == (1.0, 1.0, 1.0) for c, v in zip(shades, vel[:, 0]) if v < 1.0)
    assert all(c[0] < 1.0 for c, v in zip(shades, vel[:, 0]) if v >= 1.0)


def test_fig5_velocity_vectors_and_front_speed(tmp_path, patch):
    pos, radii, vel = patch
    F.fig5b_velocity_vectors(pos, radii, vel, 1.0, tmp_path / "f5b", v_s=0.02, time=2.45e-3)
    t = np.linspace(0, 5e-3, 30)
    curves = [Curve(t, 40 - k * 5 + np.sin(t * 1e3), np.full(30, 2.0), f"{a} mm") for k, a in enumerate((1, 2.5, 5))]
    F.fig_front_speed(curves, tmp_path / "f5a", title="circle")
    assert written(tmp_path / "f5b") and written(tmp_path / "f5a")


def test_fig8_heads(tmp_path, patch):
    pos, radii, _ = patch
    dn = heads.find_heads(pos, index="n")
    dp = heads.find_heads(pos)
    F.fig8_heads(pos, radii, dn.in_head, dp.in_head, heads.measure_heads(pos, dp), tmp_path / "f8", time=1e-3)
    assert written(tmp_path / "f8")


def test_fig9(tmp_path):
    rng = np.random.default_rng(3)
    t = np.linspace(2.5e-4, 5e-3, 20)
    F.fig9a_head_size([Curve(t, 40 - 1e3 * t, np.ones(20), "5 mm")], [Curve(t, 10 - 2e2 * t, np.ones(20) * 0.5, "5 mm")], tmp_path / "f9a")
    widths = {"1 mm": rng.normal(15, 3, 300), "5 mm": rng.normal(14, 3, 300)}
    F.fig9b_width_histogram(widths, tmp_path / "f9b")
    F.fig9c_width_vs_radius([1.0, 2.5, 5.0], [15.0, 37.0, 75.0], [3.0, 7.0, 14.0], tmp_path / "f9c")
    for name in ("f9a", "f9b", "f9c"):
        assert written(tmp_path / name)
    g = gaussian_fit(widths["5 mm"])
    assert g.mean == pytest.approx(np.mean(widths["5 mm"])) and g.std == pytest.approx(np.std(widths["5 mm"], ddof=1))
    fit = linear_fit([1.0, 2.0, 3.0], [2.0, 4.0, 6.0])
    assert fit.slope == pytest.approx(2.0) and fit.intercept == pytest.approx(0.0, abs=1e-12)
    assert fit.slope_through_origin == pytest.approx(2.0)


def test_fig10_frontal_angle(tmp_path):
    a = math.radians(60)
    pos = np.array([(-2 * k * math.cos(a) - 2 * j, 1 + 2 * k * math.sin(a)) for k in range(8) for j in range(10)])
    fa = angle.frontal_angle(pos)
    series = [Curve(np.linspace(0, 5e-3, 21), np.linspace(90, 62, 21), np.full(21, 3.0), "5 mm")]
    F.fig10_frontal_angle(pos, np.ones(len(pos)), fa, series, tmp_path / "f10", time=2e-3, a_p=5e-3)
    F.fig_head_size_vs_speed([Scatter(np.array([100, 80, 60]), np.array([40, 35, 30]), "circle")], tmp_path / "hv")
    assert written(tmp_path / "f10") and written(tmp_path / "hv")


def test_save_figure_replaces_a_suffix(tmp_path):
    fig = F.fig_front_speed([Curve(np.array([0, 1e-3]), np.array([1.0, 2.0]), np.zeros(2))])
    files = F.save_figure(fig, tmp_path / "sub" / "speed.png")
    assert [f.name for f in files] == ["speed.png", "speed.pdf"]
    assert F.save_figure(fig, None) == []


# ----------------------------------------------------------------------------- what the figures must say


def _facecolours(ax):
    return np.concatenate([c.get_facecolors() for c in ax.collections if c.get_facecolors().size])


def test_no_particle_is_a_head_at_t_zero(patch):
    """The packing at t = 0 is the initial condition: no head is coloured, whatever the mask says."""
    pos, radii, _ = patch
    everything = np.ones(len(pos), bool)
    assert set(kit.particle_colours(len(pos), everything, 0.0)) == {kit.PLAIN_COLOUR}
    assert set(kit.particle_colours(len(pos), everything, 1e-3)) == {kit.HEAD_COLOUR}
    snaps = [Snapshot(pos + [5.0 * k, 0.0], radii, 1e-3 * k, head=everything) for k in range(2)]
    fig = F.fig4_circle(snaps)
    blue = np.array(to_rgba(kit.HEAD_COLOUR))
    start, later = (np.isclose(_facecolours(ax), blue).all(axis=1) for ax in fig.axes[:2])
    assert not start.any() and later.all()


def _length_per_pixel(ax):
    box = ax.get_window_extent()
    return abs(np.diff(ax.get_xlim())[0]) / box.width, abs(np.diff(ax.get_ylim())[0]) / box.height


def test_snapshot_panels_share_one_length_scale(patch):
    """Fig. 4's panels (and Fig. 7's) draw one length per pixel, so that a shrinking head looks smaller."""
    pos, radii, _ = patch
    shrinking = [Snapshot(pos * [1.0, f] + [30.0 * k, 0.0], radii, 1e-3 * k) for k, f in enumerate((1.0, 0.6, 0.3))]
    fig = F.fig4_circle(shrinking, a_p=5e-3)
    fig.canvas.draw()
    scales = np.array([_length_per_pixel(ax) for ax in fig.axes[:3]])
    assert np.allclose(scales, scales[0], rtol=1e-3)  # the same in both directions, and in every panel
    assert np.allclose(scales[:, 0], scales[:, 1], rtol=1e-3)
    xz = [replace(s, positions=s.positions[:, [0, 1]] + [0.0, 1.0], plane="xz") for s in shrinking]
    fig = F.fig7_triangle(xz)
    fig.canvas.draw()
    scales = np.array([_length_per_pixel(ax) for ax in fig.axes[:3]])
    assert np.allclose(scales, scales[0], rtol=1e-3)


def _overprinted(ax):
    ax.figure.canvas.draw()
    boxes = [t.get_window_extent() for t in ax.get_yticklabels() if t.get_text() and t.get_visible()]
    return any(a.overlaps(b) for a, b in zip(boxes, boxes[1:]))


def test_tick_labels_of_a_thin_set_up_do_not_overprint():
    """A rectangle 170 a_p wide and 10 deep (Figs. 3b, 6a) gets a view tall enough for its tick labels."""
    rng = np.random.default_rng(1)
    pos = np.column_stack([rng.uniform(0, 10, 600), rng.uniform(-170, 170, 600)])
    radii = np.ones(600)
    fig = F.fig3_setups([Snapshot(pos, radii, plane="xy")] * 2, a_p=5e-3)
    assert not any(_overprinted(ax) for ax in fig.axes)
    fig = F.fig6_rectangle([Snapshot(pos, radii, 0.0)], a_p=5e-3)
    assert not _overprinted(fig.axes[0])


def test_time_axes_that_compare_radii_are_dimensionless():
    """Curves of several radii are drawn against t v_s / a_p; t = 0 of a front speed is not drawn."""
    t = np.linspace(0, 5e-3, 11)
    curves = [Curve(t * 5 / a, np.ones(11), np.zeros(11), f"{a} mm", a * 1e-3, 0.2 * a**2) for a in (1.0, 2.5, 5.0)]
    ax = F.fig_front_speed(curves).axes[0]
    assert ax.get_xlabel() == r"$t\,v_\mathrm{s}/a_\mathrm{p}$"
    first = curves[2]
    assert ax.lines[2].get_xdata()[0] == pytest.approx(t[1] * first.v_s / first.a_p)  # from the first frame after 0
    with pytest.raises(ValueError, match="t v_s / a_p"):
        F.fig_front_speed([replace(c, v_s=None) for c in curves])
    one = F.fig_front_speed([Curve(t, np.ones(11))]).axes[0]
    assert one.get_xlabel() == "$t$ [ms]"
    single = F.fig_front_speed(curves[2:]).axes[0]  # one radius: the paper's ms on top
    assert any(getattr(child, "get_xlabel", lambda: "")() == "$t$ [ms]" for child in single.child_axes)
    assert F.fig9a_head_size(curves, curves).axes[0].get_xlabel() == ax.get_xlabel()


def test_legends_name_every_curve_and_hide_no_data():
    """Fig. 9b's legend stands beside its bars; Fig. 10c's names the paper's angles; every series its own style."""
    rng = np.random.default_rng(3)
    widths = {f"{a:g} mm": rng.normal(12, 2.5, 200) for a in (1.0, 2.5, 5.0)}
    fig = F.fig9b_width_histogram(widths, radii={f"{a:g} mm": a * 1e-3 for a in (1.0, 2.5, 5.0)}, fit_label="5 mm")
    fig.canvas.draw()
    ax = fig.axes[0]
    legend = ax.get_legend()
    assert [t.get_text() for t in legend.get_texts()][:3] == list(widths)
    assert legend.get_texts()[3].get_text().startswith("Gaussian fit (5 mm)")
    assert legend.get_window_extent().x0 >= ax.get_window_extent().x1  # outside the axes: it hides no bar
    a = math.radians(60)
    pos = np.array([(-2 * k * math.cos(a) - 2 * j, 1 + 2 * k * math.sin(a)) for k in range(8) for j in range(10)])
    series = [Curve(np.linspace(0, 5e-3, 21), np.full(21, 70.0), np.ones(21), "5 mm", 5e-3, 0.5)]
    fig = F.fig10_frontal_angle(pos, np.ones(len(pos)), angle.frontal_angle(pos), series)
    labels = [t.get_text() for t in fig.axes[-1].get_legend().get_texts()]
    assert "5 mm" in labels and any("paper" in t for t in labels)
    groups = [Scatter(np.ones(1), np.ones(1), f"{s} {a}", a * 1e-3) for s in ("circle", "rectangle") for a in (1.0, 2.5, 5.0)]
    ax = F.fig_head_size_vs_speed(groups).axes[0]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [g.label for g in groups]
    assert len({(line.get_color(), line.get_marker()) for line in ax.lines}) == len(groups)


def test_each_radius_keeps_its_colour_and_no_two_series_look_alike():
    sizes = kit.series_styles([a * 1e-3 for a in (1.0, 2.5, 5.0)])
    assert [s.color for s in sizes] == list(kit.SIZE_COLOURS.values())
    assert kit.series_styles([5e-3])[0].color == kit.SIZE_COLOURS[5.0]  # the same in a figure of one radius
    many = kit.series_styles([None] * 12 + [1e-3])
    assert len({(s.color, s.linestyle, s.marker) for s in many}) == 13  # more curves than colours: none repeats
    assert kit.SIZE_COLOURS[1.0] not in [s.color for s in many[:12]][:4]  # the free colours come first


# Machado, Oliveira & Fernandes (2009), full severity, on linear RGB
_CVD = {
    "protanopia": [[0.152286, 1.052583, -0.204868], [0.114503, 0.786281, 0.099216], [-0.003882, -0.048116, 1.051998]],
    "deuteranopia": [[0.367322, 0.860646, -0.227968], [0.280085, 0.672501, 0.047413], [-0.011820, 0.042940, 0.968881]],
    "tritanopia": [[1.255528, -0.076749, -0.178779], [-0.078411, 0.930809, 0.147602], [0.004733, 0.691367, 0.303900]],
    "normal": np.eye(3),
}


def _lab(colour, vision):
    """CIELAB (D65) of ``colour`` as seen with ``vision``."""
    c = np.asarray(to_rgb(colour))
    linear = np.clip(np.asarray(_CVD[vision]) @ np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4), 0, 1)
    xyz = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]]) @ linear / [0.9505, 1.0, 1.089]
    f = np.where(xyz > 216 / 24389, np.cbrt(xyz), (24389 / 27 * xyz + 16) / 116)
    return np.array([116 * f[1] - 16, 500 * (f[0] - f[1]), 200 * (f[1] - f[2])])


@pytest.mark.parametrize("vision", sorted(_CVD))
def test_the_colours_stay_apart_for_colour_blind_readers(vision):
    """Every two colours of the palette, of the radii, and of the particle roles differ by ΔE*ab > 12 under
    simulated protanopia, deuteranopia and tritanopia (the old palette's closest pair: 5.8 for deuteranopes)."""
    from itertools import combinations

    from powdercloud.figures import paper

    for colours in (
        kit.PALETTE,
        list(kit.SIZE_COLOURS.values()),
        [kit.HEAD_COLOUR, kit.PLAIN_COLOUR, paper.TARGET_COLOUR, paper.CHAIN_COLOUR, paper.EXCLUDED_COLOUR],
    ):
        closest = min(np.linalg.norm(_lab(a, vision) - _lab(b, vision)) for a, b in combinations(set(colours), 2))
        assert closest > 12, (colours, vision)


def test_fig7_shading_explains_itself(patch):
    """(b) carries its grey scale; the unshaded panels are in a colour that reads as neither shade; a
    particle a hair faster than the front is light grey, not dark."""
    from powdercloud.figures import paper

    pos, radii, vel = patch
    xz = pos + [0.0, 1.0]
    fig = F.fig7_triangle([Snapshot(xz, radii, 0.0, plane="xz"), Snapshot(xz, radii, 2e-3, velocities=vel, v_f=1.0, plane="xz")])
    unshaded, shaded = fig.axes[:2]
    assert np.isclose(_facecolours(unshaded), to_rgba(paper.UNSHADED_COLOUR)).all()
    assert len(unshaded.child_axes) == 0 and len(shaded.child_axes) == 1  # the colour bar inside (b)
    hair = paper.shade_by_front(np.array([[1.001, 0.0], [2.0, 0.0], [0.5, 0.0]]), 1.0)
    assert hair[0][0] > 0.7 and hair[1][0] < 0.3 and hair[2] == (1.0, 1.0, 1.0)


def test_fig9c_says_it_has_no_experiments_and_draws_them_where_given():
    from powdercloud.figures.curves import NO_EXPERIMENTS

    ax = F.fig9c_width_vs_radius([1.0, 2.5, 5.0], [11.0, 30.0, 57.0], [2.0, 5.0, 12.0]).axes[0]
    assert [t.get_text() for t in ax.texts] == [NO_EXPERIMENTS] and "no numbers" in NO_EXPERIMENTS
    given = Widths(np.array([0.5, 1.0]), np.array([100.0, 210.0]), label="experiments (synthetic, for this test)")
    ax = F.fig9c_width_vs_radius([1.0, 2.5, 5.0], [11.0, 30.0, 57.0], [2.0, 5.0, 12.0], experiments=given).axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert not ax.texts and given.label in labels and sum(t.startswith("fit") for t in labels) == 2


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_render_movie(tmp_path, patch, suffix):
    pos, radii, _ = patch
    frames = np.stack([pos + [2.0 * k, 0.0] for k in range(4)])
    out = F.render_movie(np.arange(4) * 1e-3, frames, radii, tmp_path / f"m{suffix}", heads=[np.ones(120, bool)] * 4, fps=4)
    assert out.exists() and out.stat().st_size > 1000


# ----------------------------------------------------------------------------- the report over real runs


@pytest.fixture(scope="module")
def runs():
    from powdercloud import setups, simulation
    from powdercloud.params import PhysicalParams

    p = PhysicalParams(a_p=5e-3)
    unit = p.time_unit
    out = []
    for seed in (0, 1):
        out.append(simulation.simulate(setups.circle(n=80, params=p, seed=seed), p, 600 * 10 * unit, 30 * 10 * unit))
    out.append(simulation.simulate(setups.rectangle(n=100, params=p, seed=0), p, 600 * 10 * unit, 30 * 10 * unit))
    out.append(simulation.simulate(setups.triangle(n=80, params=p, seed=0), p, 600 * 4 * unit, 30 * 4 * unit))
    return out


@pytest.mark.slow
def test_analyze_runs_writes_analysis_and_every_figure(tmp_path, runs):
    from powdercloud.figures.runs import CAPTIONS, report_runs

    res = report_runs(runs, tmp_path)
    data = read_analysis(tmp_path)
    assert json.dumps(json_ready(data.to_dict())) == json.dumps(json_ready(res.to_dict()))  # the file round-trips through its records
    by = {(g.setup, g.n_replicas) for g in data.groups}
    assert by == {("circle", 2), ("rectangle", 1), ("triangle", 1)}
    circle = next(g for g in data.groups if g.setup == "circle")
    assert len(circle.need("heads").w_h.mean) == 20
    assert len(circle.v_f_over_v_s.mean) == len(runs[0].frames)
    assert all(v > 1 for v in circle.v_f_over_v_s.mean[1:])  # a cloud outruns a single particle
    tri = next(g for g in data.groups if g.setup == "triangle")
    assert len(tri.need("section").phi_f.mean) == 21 and len(tri.need("section").ratio.mean) == 20
    assert "rectangle" in data.w_h_vs_a_p
    names = {f.rsplit("/", 1)[-1] for f in data.figures}
    for stem in (
        "fig02_induced_field",
        "fig03_setups",
        "fig04_circle",
        "fig05a_front_speed_circle",
        "fig05b_velocity_vectors",
        "fig06abc_rectangle",
        "fig06d_front_speed_rectangle",
        "fig07abc_triangle",
        "fig07d_front_speed_triangle",
        "fig08_heads",
        "fig09a_head_size",
        "fig09b_width_histogram",
        "fig09c_width_vs_radius",
        "fig10_frontal_angle",
        "head_size_vs_speed",
    ):
        assert f"{stem}.png" in names and f"{stem}.pdf" in names
        assert written(tmp_path / stem)
        assert stem in CAPTIONS
    assert "no data" in CAPTIONS["fig09c_width_vs_radius"] and "none at t = 0" in CAPTIONS["fig04_circle"]


def test_runs_pool_only_with_the_same_kernel(runs):
    """Replicas of one set-up and radius made with different kernels are separate groups, the paper
    kernel's first, and only the paper kernel's groups enter w_h(a_p)."""
    from dataclasses import replace

    from powdercloud.analysis.runs import analyze_runs
    from powdercloud.method import Method

    circles = [runs[0], replace(runs[1], method=Method(kernel="rpy-wall")), runs[2]]
    res = analyze_runs(circles, samples=4).file()
    assert [(g.setup, g.kernel, g.n_replicas) for g in res.groups] == [("circle", "paper", 1), ("circle", "rpy-wall", 1), ("rectangle", "paper", 1)]
    assert [r.kernel for r in res.per_run] == ["paper", "rpy-wall", "paper"]
    only_wall = analyze_runs([replace(runs[2], method=Method(kernel="rpy"))], samples=4).file()
    assert only_wall.groups[0].kernel == "rpy" and only_wall.w_h_vs_a_p == {}


def test_make_movie_of_a_run(tmp_path, runs):
    from powdercloud.figures import make_movie

    out = make_movie(runs[0], tmp_path / "circle.gif", max_frames=5)
    assert out.exists() and out.stat().st_size > 1000


def test_analyze_and_movie_from_run_folders(tmp_path):
    """Run folders written by ``powdercloud run`` are read back through powdercloud.runs.read_run."""
    from typer.testing import CliRunner

    from powdercloud.cli import app
    from powdercloud.figures import make_movie, report_runs

    dirs = []
    for seed in (0, 1):
        out = tmp_path / f"circle{seed}"
        args = ["run", "circle", "--n", "60", "--t-end-ms", "0.02", "--frame-interval-ms", "0.002", "--quiet", "--seed", str(seed), "--out", str(out)]
        result = CliRunner().invoke(app, args)
        assert result.exit_code == 0, (result.stdout, result.exception)
        dirs.append(out)
    res = report_runs(dirs, tmp_path / "analysis", figures=False)
    (group,) = res.groups
    assert (group.setup, group.n_replicas, group.n) == ("circle", 2, 60)
    assert list(group.runs) == [str(d) for d in dirs]
    assert (tmp_path / "analysis" / "analysis.json").exists()
    movie = make_movie(dirs[0], tmp_path / "analysis" / "circle.gif", max_frames=4)
    assert movie.stat().st_size > 1000


def test_a_set_up_of_ones_own_gets_its_snapshots(tmp_path):
    """analyze draws t = 0, t_end / 2 and t_end for an initial state built in Python or read from a file."""
    from powdercloud import setups
    from powdercloud.figures.runs import report_runs
    from powdercloud.params import PhysicalParams
    from powdercloud.simulation import simulate
    from powdercloud.state import Configuration

    rng = np.random.default_rng(0)
    radii = setups.random_radii(60, 0.05, rng)
    positions = setups.random_packing(
        lambda p: (p[:, 0] / 20) ** 2 + (p[:, 1] / 10) ** 2 < 1, np.array([-20.0, -10.0]), np.array([20.0, 10.0]), radii, rng
    )
    params = PhysicalParams(a_p=5e-3)
    traj = simulate(Configuration(positions, radii, "xy", "ellipse"), params, 200 * params.time_unit, 20 * params.time_unit)
    report_runs([traj], tmp_path)
    assert (tmp_path / "snapshots_ellipse.png").stat().st_size > 0
