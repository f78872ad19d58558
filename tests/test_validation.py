"""The validation page (powdercloud.validation): its exact references checked against each other and
against the published limits, its fast rows (each passes or is a declared known limit), the page.

Units: lengths in the radius a; speeds over U_s, mobilities over 1 / (6 pi mu a).
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from helpers import invoke

from powdercloud.validation import checks, nearwall, references, twospheres
from powdercloud.validation.page import LONG_RESULTS, WALL_PAIR_RESULTS, validate

DOCS = Path(__file__).parent.parent / "docs"

pytestmark = [pytest.mark.usefixtures("single_thread"), pytest.mark.slow]  # the validation against the literature: the full suite runs it


# ----------------------------------------------------------------------------- the exact references


@pytest.mark.parametrize("s, tol", [(2.1, 1e-5), (2.5, 1e-10), (3.0, 1e-10), (6.0, 1e-12), (20.0, 1e-12)])
def test_two_exact_solutions_agree_along_the_line_of_centres(s, tol):
    """Stimson & Jeffery's closed form (bispherical) and Jeffrey & Onishi's X^A series (recurrences):
    two independent exact results for two spheres moving together along their line of centres."""
    assert twospheres.along_speed(s) == pytest.approx(twospheres.stimson_jeffery(s), rel=tol)


def test_stimson_jeffery_at_contact_and_far_away():
    """At contact the drag on each sphere is 0.6451 of Stokes's (Stimson & Jeffery's table); far away the
    speeds follow Batchelor's (1976) series, whose error is O(s^-6)."""
    assert 1 / twospheres.stimson_jeffery(2 * (1 + 1e-8)) == pytest.approx(0.64514, abs=1e-5)
    for s in (6.0, 10.0, 20.0):
        assert twospheres.stimson_jeffery(s) == pytest.approx(references.batchelor_pair(s)[0], abs=12 / s**6)


@pytest.mark.parametrize("s", [2.001, 2.1, 2.5, 4.0, 10.0])
def test_two_sphere_resistance_is_symmetric_positive_definite(s):
    """The grand resistance matrix assembled from Jeffrey & Onishi's functions (with the sign rules of
    their Eqs. 1.6-1.9) is symmetric and positive definite: the dissipation of every motion is positive."""
    r = twospheres.grand_resistance(s)
    np.testing.assert_allclose(r, r.T, rtol=0, atol=1e-12)
    assert np.linalg.eigvalsh(r)[0] > 0


def test_across_far_field_and_contact():
    """Across the line of centres: Batchelor's series far away (error O(s^-8)), the counter-rotation
    of the far field (each sphere turns with half the vorticity of the other's Stokeslet, -(3/4)(a/r)^2
    U_s / a), and at contact the speed of a pair that does not rotate, approached from above."""
    for s in (6.0, 10.0, 20.0):
        assert twospheres.across_speed(s) == pytest.approx(references.batchelor_pair(s)[1], abs=3 / s**8)
    force = np.zeros(12)
    force[[2, 5]] = 1.0
    motion = np.linalg.solve(twospheres.grand_resistance(20.0), force)
    assert motion[7] == pytest.approx(-0.75 / 20.0**2, rel=1e-3)
    assert motion[10] == pytest.approx(-motion[7], rel=1e-12)
    contact = twospheres.contact_across()
    assert contact == pytest.approx(1.37996, abs=1e-5)
    assert contact < twospheres.across_speed(2 + 1e-6) < twospheres.across_speed(2 + 1e-4)


def test_series_order_is_enough():
    """The resistance functions change by less than 1e-4 when the series is cut at 80 terms instead of
    120, even at a gap of 1e-4 a."""
    for s in (2.0001, 2.01, 2.5):
        assert twospheres.across_speed(s, 80) == pytest.approx(twospheres.across_speed(s), abs=1e-4)


@pytest.mark.parametrize("h", [3.0, 6.0, 11.0])
def test_wall_far_from_it_follows_the_reflections(h):
    """Far from the wall the exact parallel mobility (O'Neill; Dean & O'Neill) follows Faxén's series, the
    normal one (Brenner) Schäffer et al.'s fit to it; both to the order of their next term."""
    x = 1 / h
    assert nearwall.oneill_parallel(h) == pytest.approx(references.faxen_parallel(h), abs=2 * x**6)
    assert nearwall.brenner_normal(h) == pytest.approx(references.normal_reflections(h), rel=1e-3)


@pytest.mark.parametrize("gap", [1e-3, 3e-3])
def test_wall_near_contact_follows_lubrication(gap):
    """Near contact the bispherical series follow Goldman, Cox & Brenner's (parallel: the translating
    sphere's force, the coupling, the rotating sphere's couple) and Cox & Brenner's (normal) limits, to
    their O(gap ln gap) error; and the coupling is one number in both problems (reciprocity)."""
    r = nearwall.parallel_resistance(1 + gap)
    force, coupling, couple = references.goldman_cox_brenner(gap)
    assert r[0, 0] == pytest.approx(force, rel=5e-3)
    assert abs(r[0, 1]) == pytest.approx(coupling, rel=2e-2)
    assert r[1, 1] == pytest.approx(couple, rel=5e-3)
    assert r[0, 1] == pytest.approx(r[1, 0], rel=1e-9)
    assert nearwall.brenner_normal(1 + gap) == pytest.approx(references.cox_brenner_normal(gap), rel=5e-3)


def test_brenner_at_a_tenth_of_the_radius():
    """The number the issue quotes: normal mobility 0.0873 at a gap of 0.1 a (Brenner 1961)."""
    assert nearwall.brenner_normal(1.1) == pytest.approx(0.08727, abs=1e-5)


# ----------------------------------------------------------------------------- the rows and the page


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    """The page written into a fresh folder with the committed long results: the fast checks computed,
    the long rows redrawn."""
    out = tmp_path_factory.mktemp("docs")
    (out / LONG_RESULTS).parent.mkdir(parents=True)
    for kept in (LONG_RESULTS, WALL_PAIR_RESULTS):
        shutil.copy(DOCS / kept, out / kept)
    return validate(out)


def test_every_row_passes_or_is_a_known_limit(result):
    bad = [r for r in result.rows if r.status not in (checks.PASS, checks.LIMIT)]
    assert not bad, bad
    assert all(r.note for r in result.rows if r.status == checks.LIMIT)
    assert {f.key for f in result.families} == {"clouds", "two_spheres", "wall", "kernels", "wall-pairs"}


def test_the_rows_say_what_rpy_gets_wrong(result):
    """The known limits the page must show: two spheres at contact along their line of centres (1.5500
    exact, RPY 1.625) and the wall kernel normal to the wall at a gap of 0.1 a (0.0873 exact, 0.2753)."""
    rows = {r.compared: r for r in result.rows}
    along = rows["along the line of centres, r = 2 a: U/U_s, RPY"]
    assert (along.reference, along.ours, along.status) == (pytest.approx(1.5500, abs=1e-4), pytest.approx(1.625, abs=1e-6), checks.LIMIT)
    normal = rows["normal, gap 0.1 a: mobility, rpy-wall"]
    assert normal.reference == pytest.approx(0.08727, abs=1e-5) and normal.ours == pytest.approx(0.27531, abs=1e-5)
    assert normal.status == checks.LIMIT
    far = rows["normal, gap 10 a: mobility, rpy-wall"]
    assert far.status == checks.PASS


def test_long_rows_cover_n_to_ten_to_the_fifth(result):
    clouds = [r for r in result.rows if r.compared.startswith(("ball", "disk"))]
    assert any("N = 100000" in r.compared and "(fmm)" in r.compared for r in clouds)
    assert all(r.status == checks.PASS for r in clouds)


def test_the_page_and_its_figures(result):
    """Every family has its section; every source a row cites is listed under a heading (its link's
    anchor); the figures are small PNGs the page shows."""
    text = result.page.read_text()
    for i, family in enumerate(result.families, 1):
        assert f"## {i}. {family.title}" in text
    for row in result.rows:
        assert f"[{row.source}](#{row.source})" in text and f"### {row.source}\n\n{references.SOURCES[row.source]}" in text
    assert len(result.figures) == 3
    for figure in result.figures:
        assert figure.suffix == ".png" and 0 < figure.stat().st_size < 200_000
        assert str(figure.relative_to(result.page.parent).as_posix()) in text


def test_the_command_refuses_what_it_cannot_do(tmp_path):
    r = invoke("validate", "--fast", "--recompute", "--out", tmp_path)
    assert r.exit_code == 2 and "ask for one of them" in r.output
    r = invoke("validate", "--out", tmp_path)
    assert r.exit_code == 2 and "no kept long results" in r.output and "--recompute" in r.output
    r = invoke("validate", "--write", "--fast")  # the committed page keeps every row
    assert r.exit_code == 2 and "leave out --fast" in r.output
    r = invoke("validate", "--write", "--out", tmp_path)
    assert r.exit_code == 2 and "leave out --out" in r.output


def test_the_continuum_laws():
    """The N -> infinity limits: the ball's speed-up is the Hadamard-Rybczynski drop's, (6/5) N a / R,
    the disk's 6 N a / (pi R); the finite-N terms vanish relative to them."""
    n = 10**8
    assert references.continuum_speedup("ball", n, 0.05) / references.continuum_speedup("ball", n, 0.05, finite=False) == pytest.approx(1, abs=1e-4)
    radius = (n / 0.05) ** (1 / 3)
    assert references.continuum_speedup("ball", n, 0.05, finite=False) == pytest.approx(6 * n / (5 * radius))
    assert references.continuum_speedup("disk", n, 0.1, finite=False) == pytest.approx(6 * n / (math.pi * math.sqrt(n / 0.1)))
