"""Tests of kinhand_ros.core.body_pixels: step 1's pixel passes against plain numpy."""

import cv2
import numpy as np
import pytest

from kinhand_ros.core import body_pixels


def _scene(seed: int = 2):
    rng = np.random.default_rng(seed)
    depth = rng.integers(800, 3000, size=(40, 50)).astype(np.uint16)
    depth[rng.random(depth.shape) < 0.1] = 0                   # holes
    index = np.full(depth.shape, 255, np.uint8)
    index[8:30, 12:33] = 1
    index[20:35, 30:45] = 2
    return depth, index


def test_index_mask_is_the_value_and_its_bounding_rect():
    _, index = _scene()
    crop = index[3:38, 5:48]                                   # a strided view
    mask, left, top, width, height = body_pixels.index_mask(crop, 2)
    np.testing.assert_array_equal(mask, crop == 2)
    assert (left, top, width, height) == cv2.boundingRect(mask.view(np.uint8))
    assert body_pixels.index_mask(crop, 7)[1:] == (0, 0, 0, 0)


@pytest.mark.parametrize('whole_image', [True, False])
def test_masked_box_keeps_the_body_readings_and_drops_the_holes_from_the_mask(whole_image):
    depth, index = _scene()
    top, left, bottom, right = 3, 5, 38, 48                    # the crop
    crop = depth[top:bottom, left:right]
    mask = index[top:bottom, left:right] == 1
    expected_mask = mask & (crop > 0)
    box = (4, 6, 29, 30)
    if whole_image:
        masked = body_pixels.masked_box(depth, top, left, mask, *box)
    else:
        masked = body_pixels.masked_box(np.ascontiguousarray(crop), 0, 0, mask, *box)
    rows, cols = slice(box[0], box[2]), slice(box[1], box[3])
    np.testing.assert_array_equal(masked, np.where(expected_mask, crop, 0)[rows, cols])
    assert masked.dtype == np.uint16
    np.testing.assert_array_equal(mask, expected_mask)       # the holes left the mask
    # A box past the crop's edge is clipped to it.
    assert body_pixels.masked_box(depth, top, left, mask.copy(), 30, 40, 99, 99).shape == (5, 3)


def test_to_metres_takes_the_filter_on_the_body_and_the_reading_where_it_found_none():
    depth, index = _scene()
    mask = (index == 1) & (depth > 0)
    box = (6, 10, 32, 35)
    masked = body_pixels.masked_box(depth, 0, 0, mask, *box)
    filtered = cv2.medianBlur(masked, 5)
    filtered[0, :] = 0                                         # the filter found nothing here
    metres, raw_metres = body_pixels.to_metres(filtered, masked, mask, box[0], box[1],
                                               np.float32(0.001))
    full_filtered = np.zeros(depth.shape, np.uint16)
    full_masked = np.zeros(depth.shape, np.uint16)
    full_filtered[box[0]:box[2], box[1]:box[3]] = filtered
    full_masked[box[0]:box[2], box[1]:box[3]] = masked
    value = np.where(full_filtered > 0, full_filtered, full_masked).astype(np.float32)
    np.testing.assert_array_equal(metres, np.where(mask, value * np.float32(0.001), 0))
    np.testing.assert_array_equal(raw_metres, np.where(
        mask, full_masked.astype(np.float32) * np.float32(0.001), 0))
    assert metres.dtype == raw_metres.dtype == np.float32
    assert not np.signbit(metres).any()


def test_passes_into_reused_buffers_write_every_pixel_as_new_arrays_get_them():
    depth, index = _scene()
    buffers = body_pixels.RegionBuffers()
    for value, box in ((1, (6, 10, 32, 35)), (2, (18, 28, 37, 47))):
        stale = buffers.take('mask', index.shape, np.bool_)
        stale[:] = True                                        # what the last body left
        for name in ('metres', 'raw_metres'):
            buffers.take(name, index.shape, np.float32)[:] = np.float32(7.0)
        expected_mask, *expected_bounds = body_pixels.index_mask(index, value)
        mask, *bounds = body_pixels.index_mask(index, value,
                                               buffers.take('mask', index.shape, np.bool_))
        np.testing.assert_array_equal(mask, expected_mask)
        assert bounds == expected_bounds and np.shares_memory(mask, stale)
        masked = body_pixels.masked_box(depth, 0, 0, mask, *box)
        body_pixels.masked_box(depth, 0, 0, expected_mask, *box)
        filtered = cv2.medianBlur(masked, 5)
        expected = body_pixels.to_metres(filtered, masked, mask, box[0], box[1],
                                         np.float32(0.001))
        reused = body_pixels.to_metres(
            filtered, masked, mask, box[0], box[1], np.float32(0.001),
            buffers.take('metres', index.shape, np.float32),
            buffers.take('raw_metres', index.shape, np.float32))
        for got, want in zip(reused, expected):
            np.testing.assert_array_equal(got, want)


def test_region_buffers_grow_to_the_largest_crop_and_are_reused():
    buffers = body_pixels.RegionBuffers()
    first = buffers.take('metres', (20, 30), np.float32)
    smaller = buffers.take('metres', (10, 12), np.float32)
    assert smaller.shape == (10, 12) and smaller.flags.c_contiguous
    assert np.shares_memory(first, smaller)
    larger = buffers.take('metres', (40, 30), np.float32)
    assert larger.shape == (40, 30) and not np.shares_memory(first, larger)
    assert buffers.take('mask', (10, 12), np.bool_).dtype == np.bool_
