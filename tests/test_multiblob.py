"""The multiblob reference for spheres near the wall (powdercloud.validation.multiblob): its pieces
against independent results (Blake's tensor by central differences, the icosphere's counts, the
exact mobilities of one sphere), its symmetry, and the kept references of the validation page."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from powdercloud.validation import multiblob as mb
from powdercloud.validation import nearwall, wallpairs
from powdercloud.validation.references import blake

KEPT = Path(__file__).resolve().parents[1] / "docs" / "validation" / "wall_pairs.json"


def test_the_closed_form_image_is_blakes_tensor():
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-2, 2, (4, 3)), rng.uniform(-2, 2, (3, 3))
    x[:, 2], y[:, 2] = rng.uniform(0.3, 3, 4), rng.uniform(0.3, 3, 3)
    image = mb.blake_image(x, y)

    def stokeslet(r):
        d = np.linalg.norm(r)
        return (np.eye(3) / d + np.outer(r, r) / d**3) / (8 * math.pi)

    for i in range(4):
        for j in range(3):
            np.testing.assert_allclose(image[i, :, j, :] + stokeslet(x[i] - y[j]), blake(x[i], y[j]), atol=1e-10)
    # reciprocity: G_ab(x, y) = G_ba(y, x)
    np.testing.assert_allclose(mb.blake_image(y, x), image.transpose(2, 3, 0, 1), atol=1e-14)


@pytest.mark.parametrize("level, count", [(0, 12), (1, 42), (2, 162), (3, 642)])
def test_the_icosphere_has_its_vertices_on_the_unit_sphere(level, count):
    v = mb.icosphere(level)
    assert v.shape == (count, 3)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-14)
    assert np.abs(v.mean(axis=0)).max() < 1e-12  # no preferred direction


def test_a_shell_of_12_blobs_has_the_known_blob_radius():
    """RigidMultiblobsWall's 12-blob sphere: blob radius 0.416 of the sphere's hydrodynamic radius."""
    assert mb.spacing(0) == pytest.approx(0.416, abs=1e-3)


@pytest.mark.parametrize("h, tolerance", [(1.5, 0.02), (3.0, 0.002)])
def test_one_resolved_sphere_has_the_exact_mobilities_near_the_wall(h, tolerance):
    """At 162 blobs within 2 % (h = 1.5 a) and 0.2 % (3 a) of Brenner's normal and O'Neill's parallel
    mobility, and closer at 642."""
    errors = []
    for level in (2, 3):
        m = mb.sphere_mobilities(np.array([[0.0, 0.0, h]]), level)[0, :, 0, :]
        errors.append(max(abs(m[0, 0] / nearwall.oneill_parallel(h) - 1), abs(m[2, 2] / nearwall.brenner_normal(h) - 1)))
    assert errors[0] < tolerance and errors[1] < errors[0]


def test_the_grand_mobility_is_symmetric_and_positive_definite():
    g = mb.grand_mobility(np.array([[0.0, 0.0, 1.6], [2.7, 0.4, 2.2]]), 1)
    np.testing.assert_allclose(g, g.T, atol=1e-10 * np.abs(g).max())
    assert np.linalg.eigvalsh(g).min() > 0


def test_a_blob_through_the_wall_is_refused():
    with pytest.raises(ValueError, match="reaches the wall"):
        mb.sphere_mobilities(np.array([[0.0, 0.0, 1.05]]), 1)


def test_the_extrapolation_recovers_a_power_law_limit():
    h = np.array([mb.spacing(k) for k in mb.LEVELS])
    limit, change = mb.extrapolate(np.column_stack([2.0 + 0.3 * h**2, -1.0 + 0.1 * h]))
    np.testing.assert_allclose(limit, [2.0, -1.0], atol=1e-12)
    assert (change > 0).all()


def test_the_kept_references_give_a_page_family_without_failures():
    family = wallpairs.wall_pair_family(wallpairs.read_references(KEPT))
    assert len(family.rows) == len(wallpairs.HEIGHTS) * 2 + len(wallpairs.PAIRS) * len(wallpairs.KERNELS) * len(wallpairs.COMPONENTS)
    assert {r.status for r in family.rows} <= {"pass", "known limit"}
    assert all(r.status == "pass" for r in family.rows if r.compared.startswith("the multiblob reference"))


@pytest.mark.slow
def test_the_kept_references_are_what_the_reference_computes():
    kept = json.loads(KEPT.read_text())
    h, s = wallpairs.PAIRS[3]
    fresh = wallpairs._extrapolated(
        np.array([[0.0, 0.0, h], [s, 0.0, h]]), lambda m: np.array([m[0, :, 1, :][ij] for ij in wallpairs.COMPONENTS.values()])
    )
    np.testing.assert_allclose(fresh["value"], kept["pairs"][f"{h:g},{s:g}"]["value"], rtol=1e-9)
