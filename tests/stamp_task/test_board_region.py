"""The board search region: grown bounding box clipped to the image, and the "holds the board" test."""

import numpy as np

from stamp_task.board_region import PixelRegion, RegionConfig

CFG = RegionConfig(margin_spans=1.0, min_margin_px=10.0, edge_px=3.0)


def test_region_grows_by_the_span_and_clips_to_the_image():
    """Points spanning 20 x 10 px grow by 20 px on every side; near the top-left corner the region stops at 0."""
    r = PixelRegion.around(np.array([[100.0, 50.0], [120.0, 60.0]]), 640, 480, CFG)
    assert (r.x0, r.y0, r.x1, r.y1) == (80, 30, 140, 80)
    np.testing.assert_array_equal(r.offset, [80.0, 30.0])
    corner = PixelRegion.around(np.array([[2.0, 3.0], [12.0, 8.0]]), 640, 480, CFG)
    assert (corner.x0, corner.y0) == (0, 0) and not corner.is_full_frame
    assert PixelRegion.around(np.array([[0.0, 0.0], [639.0, 479.0]]), 640, 480, CFG).is_full_frame


def test_no_region_without_a_point_in_the_image():
    """Points all outside the image or NaN (behind the camera) give no region."""
    assert PixelRegion.around(np.array([[-50.0, 10.0], [700.0, 10.0]]), 640, 480, CFG) is None
    assert PixelRegion.around(np.full((4, 2), np.nan), 640, 480, CFG) is None


def test_crop_shift_maps_back_to_the_full_image():
    """A pixel at (x, y) of the crop is pixel (x + x0, y + y0) of the image."""
    image = np.arange(480 * 640, dtype=np.int64).reshape(480, 640)
    r = PixelRegion(80, 30, 140, 80, 640, 480)
    crop = r.crop(image)
    assert crop.shape == (50, 60) and crop.flags.c_contiguous
    x, y = np.array([5, 7]) + r.offset.astype(int)
    assert crop[7, 5] == image[y, x]


def test_holds_checks_cut_edges_only():
    """A point within `edge_px` of a cut edge is not held; beyond an edge on the image border it still is (the full
    frame would not see it either); NaN is never held."""
    r = PixelRegion(0, 30, 140, 80, 640, 480)  # left edge on the image border, the other three cut
    assert r.holds(np.array([[50.0, 50.0]]), 3.0)
    assert not r.holds(np.array([[50.0, 31.0]]), 3.0)  # 1 px from the cut top edge
    assert not r.holds(np.array([[139.0, 50.0]]), 3.0)
    assert r.holds(np.array([[-5.0, 50.0]]), 3.0)  # beyond the image's left border
    assert not r.holds(np.array([[np.nan, 50.0]]), 3.0)
