import numpy as np
import pytest

from sixdof.camera import Intrinsics, project
from sixdof.markers import depth_edges, inpaint_telea, remove_markers, visible_markers

INTR = Intrinsics(365.456, 365.456, 63.5, 63.5, 128, 128)


def scene(rng):
    """A plane at 0.8 m (the object) over a far background, with one marker patch of spikes."""
    true = np.full((128, 128), 2.0, np.float32)
    true[20:110, 20:110] = 0.8
    rendered = np.where(true < 1.0, true, 0.0).astype(np.float32)   # the object's render
    meas = true + rng.normal(0, 0.0015, true.shape).astype(np.float32)
    centre = np.array([[0.0, 0.0, 0.8]])                              # on the plane, image centre
    uv, _ = project(centre, INTR)
    u, v = np.rint(uv[0]).astype(int)
    patch = (slice(v - 4, v + 5), slice(u - 4, u + 5))
    spikes = rng.random((9, 9)) < 0.4
    meas[patch] = np.where(spikes, meas[patch] + rng.normal(0, 0.25, (9, 9)), meas[patch])
    meas[patch] = np.where(rng.random((9, 9)) < 0.25, 0.0, meas[patch])
    return true, rendered, meas, centre, patch


def test_visible_and_occluded_markers(rng):
    true, rendered, meas, centre, _ = scene(rng)
    vis, uv = visible_markers(meas, centre, INTR)
    assert vis.tolist() == [True]
    hidden = meas.copy()
    hidden[50:80, 50:80] = 0.5  # something in front of the marker
    vis, _ = visible_markers(hidden, centre, INTR)
    assert vis.tolist() == [False]


def test_removal_restores_the_patch_and_spares_background(rng):
    true, rendered, meas, centre, patch = scene(rng)
    vis, uv = visible_markers(meas, centre, INTR)
    fixed, mask, windows = remove_markers(meas, rendered, uv, vis, window=10, noise_sigma_m=0.001, rng=rng)
    before = np.sqrt(np.mean((meas[patch] - true[patch]) ** 2))
    after = np.sqrt(np.mean((fixed[patch] - true[patch]) ** 2))
    assert before > 0.1 and after < 0.003
    assert mask.sum() == 100 and windows.sum() == 100
    assert np.array_equal(fixed[~mask], meas[~mask])  # nothing else changes
    # near the silhouette the background pixels of a window are left as measured
    uv_edge = np.array([[20.0, 64.0]])
    fixed2, mask2, win2 = remove_markers(meas, rendered, uv_edge, [True], window=10)
    assert win2.sum() == 100 and mask2.sum() == 50 and np.array_equal(fixed2[win2 & ~mask2], meas[win2 & ~mask2])


def test_silhouette_band_takes_the_render_only_where_the_measurement_agrees(rng):
    true, rendered, meas, centre, patch = scene(rng)
    band = depth_edges(rendered, width_px=2)
    # the band is the two object columns/rows along the silhouette, nothing inside
    assert band[64, 20] and band[64, 21] and not band[64, 22] and not band[64, 19]
    assert band.sum() == 90 * 90 - 86 * 86
    # a marker on the left edge: a measured background pixel in the band becomes a hole,
    # an agreeing one takes the render, interior pixels take the render whatever was measured
    meas = meas.copy()
    meas[60, 20], meas[61, 20], meas[62, 24] = 2.0, 0.801, 1.3
    fixed, mask, _ = remove_markers(meas, rendered, np.array([[20.0, 64.0]]), [True], window=10, noise_sigma_m=0.0)
    assert fixed[60, 20] == 0.0 and mask[60, 20]
    assert fixed[61, 20] == pytest.approx(0.8) and fixed[62, 24] == pytest.approx(0.8)
    # edge_px = 0 trusts the render everywhere, as the paper does
    fixed0, _, _ = remove_markers(meas, rendered, np.array([[20.0, 64.0]]), [True], window=10, noise_sigma_m=0.0, edge_px=0)
    assert fixed0[60, 20] == pytest.approx(0.8)


def test_telea_fills_holes_from_the_surroundings(rng):
    true, rendered, meas, centre, patch = scene(rng)
    m = np.zeros(meas.shape, bool)
    m[patch] = True
    out = inpaint_telea(meas, m)
    assert np.all(out[m] > 0) and np.abs(out[m] - 0.8).max() < 0.05


def test_beyond_the_first_ring_the_render_is_trusted(rng):
    """A time-of-flight sensor mixes surfaces only in pixels next to a depth step (ring 1): there a
    disagreeing or missing measurement leaves a hole. One pixel further in, without a footprint
    test, a missing or disagreeing measurement (the marker's artefact) takes the render; a band two
    pixels wide holes both rings."""
    true, rendered, meas, centre, patch = scene(rng)
    meas = meas.copy()
    meas[63, 20], meas[63, 21], meas[64, 20], meas[64, 21] = 0.0, 0.0, 1.5, 1.5
    uv = np.array([[20.0, 64.0]])
    fixed, _, _ = remove_markers(meas, rendered, uv, [True], window=10, noise_sigma_m=0.0)
    assert fixed[63, 20] == 0.0 and fixed[64, 20] == 0.0
    assert fixed[63, 21] == pytest.approx(0.8) and fixed[64, 21] == pytest.approx(0.8)
    fixed2, _, _ = remove_markers(meas, rendered, uv, [True], window=10, noise_sigma_m=0.0, edge_px=2)
    assert fixed2[63, 21] == 0.0 and fixed2[64, 21] == 0.0 and fixed2[63, 22] == pytest.approx(0.8)


def test_the_footprint_test_finds_a_thin_gap_the_pixel_grid_misses():
    """A slit 0.3 px wide through the object, at a slant: sampled once per pixel (the depth
    image's own render) it is a dashed line; in a render 4 times finer it is whole. Every pixel
    whose centre lies within the reach of the slit's axis is flagged (checked against the
    distance to the line, a different computation), none beyond the square window's reach along
    the line's normal (reach times the normal's L1 norm), give or take the slit's half-width, one
    fine pixel and the samples' 1/8 px offset from the pixel centres."""
    from sixdof.markers import FINE_SCALE, footprint_steps

    s, H, W = FINE_SCALE, 40, 40
    vf, uf = np.mgrid[0:H * s, 0:W * s]
    # fine pixel -> coarse coordinates (coarse pixel centres at integers)
    uc, vc = (uf + 0.5) / s - 0.5, (vf + 0.5) / s - 0.5
    a, b, c = 1.0, -0.3, -12.0                        # the slit's axis: u - 0.3 v - 12 = 0
    dist = lambda u, v: np.abs(a * u + b * v + c) / np.hypot(a, b)
    fine = np.where(dist(uc, vc) < 0.15, 0.0, 0.8).astype(np.float32)
    coarse = fine[(s - 1) // 2::s, (s - 1) // 2::s]  # one sample per pixel (near its centre)
    rows, cols = np.mgrid[0:H, 0:W] * s + (s - 1) // 2
    flagged = footprint_steps(fine, rows, cols, s, reach_px=1.25)
    pv, pu = np.mgrid[0:H, 0:W]
    d = dist(pu, pv)
    inside = (pv > 3) & (pv < H - 4)                   # away from the image border
    slack = 0.15 + 1.0 / s + 0.125
    assert flagged[inside & (d <= 1.25 - slack)].all()
    l1 = (abs(a) + abs(b)) / np.hypot(a, b)
    assert not flagged[inside & (d > 1.25 * l1 + slack)].any()
    # the pixel grid alone misses most of the slit: the dashes
    assert (coarse[inside] == 0).sum() < 0.5 * inside[:, 0].sum()
    assert not footprint_steps(np.full((40, 40), 0.8, np.float32), rows[:10, :10], cols[:10, :10], s).any()


def test_fine_window_rays_land_where_the_finer_camera_projects_them():
    """Each distorted pixel's ray, projected by the fine window's intrinsics (an independent
    pinhole projection), lands on the fine pixel the window names for it."""
    from sixdof.camera import PinholeToDistorted, undistort_pixels

    intr = Intrinsics(365.0, 365.0, 255.0, 211.0, 512, 424, dist=(0.09, -0.27, 0.0, 0.0, 0.09))
    mapper = PinholeToDistorted(intr)
    rows, cols = slice(100, 130), slice(300, 341)
    fine, (r, c) = mapper.fine_window(rows, cols, 4, 2.0)
    vv, uu = np.mgrid[rows, cols]
    xy = undistort_pixels(np.column_stack([uu.ravel(), vv.ravel()]).astype(np.float64), intr)
    u_f = fine.fx * xy[:, 0] + fine.cx
    v_f = fine.fy * xy[:, 1] + fine.cy
    assert np.abs(u_f - c.ravel()).max() <= 0.5 + 1e-6 and np.abs(v_f - r.ravel()).max() <= 0.5 + 1e-6
    # the margin: 2 pinhole pixels = 8 fine pixels on every side
    assert c.min() >= 8 and r.min() >= 8 and c.max() <= fine.width - 9 and r.max() <= fine.height - 9


def test_pixels_near_an_occluder_and_its_artefacts(rng):
    """A panel 0.3 m in front covers the left part of a marker's window: the object pixels within
    two pixels of it are edge pixels (a disagreeing measurement leaves a hole); the panel's own
    pixels keep an agreeing measurement and lose an artefact spike."""
    true, rendered, meas, centre, patch = scene(rng)
    meas = meas.copy()
    meas[:, :61] = 0.5 + rng.normal(0, 0.001, (128, 61)).astype(np.float32)
    meas[64, 62], meas[64, 66] = 1.4, 1.4           # spikes 1 and 5 px from the panel
    meas[66, 59] = 0.9                               # a spike on the panel
    uv = np.array([[64.0, 64.0]])
    fixed, mask, _ = remove_markers(meas, rendered, uv, [True], window=10, noise_sigma_m=0.0)
    assert fixed[64, 62] == 0.0 and mask[64, 62]
    assert fixed[64, 66] == pytest.approx(0.8)
    assert fixed[66, 59] == 0.0 and mask[66, 59]
    assert fixed[65, 59] == meas[65, 59] and not mask[65, 59]
    # occluder_px = 0: only the occluder's artefact is handled
    fixed0, _, _ = remove_markers(meas, rendered, uv, [True], window=10, noise_sigma_m=0.0, occluder_px=0)
    assert fixed0[64, 62] == pytest.approx(0.8)


def test_pixels_swept_by_a_moving_edge_are_edge_pixels(rng):
    from sixdof.markers import swept_by_motion

    true, rendered, meas, centre, patch = scene(rng)
    start = rendered.copy()
    end = np.zeros_like(rendered)
    end[20:110, 26:116] = 0.8                     # the object moved 6 px right during the frame
    swept = swept_by_motion(start, end)
    assert swept[64, 20:26].all() and swept[64, 110:116].all() and not swept[64, 26:110].any()
    assert np.array_equal(swept, swept_by_motion(end, start))
    meas = meas.copy()
    meas[62:67, 22] = 2.0                           # a mixed measurement inside the swept band
    meas[60, 24] = 0.8005                           # one that agrees with the render
    uv = np.array([[24.0, 64.0]])
    fixed, mask, _ = remove_markers(meas, rendered, uv, [True], window=10, noise_sigma_m=0.0, swept=swept)
    assert (fixed[62:67, 22] == 0.0).all() and mask[62:67, 22].all()
    assert fixed[60, 24] == pytest.approx(0.8)
    assert fixed[64, 27] == pytest.approx(0.8)     # outside the band: the render
    still, _, _ = remove_markers(meas, rendered, uv, [True], window=10, noise_sigma_m=0.0)
    assert still[64, 22] == pytest.approx(0.8)     # without motion the same pixel takes the render
