"""The compiled pixel loops of the hand search (step 4), used by ``hand_centroid``.

``arm_hand_kernel`` crops one arm's hand region from its body region, grows the paper's
region B there and runs ``hand_kernel``: the back-projected pixels, the mean shift of a
hand-shaped cylinder over them and the hand grown around its core (``hand_mean_shift``),
its robust depth and the flying pixels at its silhouette.
"""

import math

import numba
import numpy as np

from kinhand_ros.core.arm_segmentation import front_connected_to
from kinhand_ros.core.capsules import in_capsules
from kinhand_ros.core.hand_mean_shift import grown_hand, guesses_across, mean_shift, within

# A flying pixel may lie this far beyond the hand's kept pixels along the forearm (rounding
# only: one in the column of the hand's last pixel lies no farther along than that pixel).
_FLYING_MARGIN_M = 1e-6
# The hand's depth is the mean of its pixels' depths within this of their median.
HAND_INLIER_M = 0.08


@numba.njit(cache=True, nogil=True)
def _hand_crop(body_shape: tuple, camera: np.ndarray, elbow: np.ndarray, wrist: np.ndarray,
               axis: np.ndarray, kinematic_hand: np.ndarray, starts: np.ndarray,
               settings: np.ndarray):
    """The crop of one arm's hand search in the body's crop, and the projected points.

    The points are the kinematic hand, the reach of the search (the wrist, the capsule's
    far end and every guess), then the seeds of region B (``settings[8:]``: fractions of
    the way from the elbow to the kinematic hand). The crop lies around the reach's
    projections, a margin of the crop radius at the nearest of them, clipped to the body's
    crop.

    Returns:
        (found, top, bottom, left, right, (P, 2) pixels of the points); not found where a
        point lies behind the camera, the kinematic hand outside the image or the crop is
        empty.
    """
    fx, fy, cx, cy = camera[0], camera[1], camera[2], camera[3]
    image_width, image_height, origin_top, origin_left = camera[4], camera[5], camera[6], camera[7]
    length, crop_radius_m, fractions = settings[0], settings[7], settings[8:]
    n_reach = 2 + starts.shape[0]
    points = np.empty((1 + n_reach + fractions.size, 3))
    pixels = np.empty((points.shape[0], 2))
    for axis_index in range(3):
        points[0, axis_index] = kinematic_hand[axis_index]
        points[1, axis_index] = wrist[axis_index]
        points[2, axis_index] = wrist[axis_index] + length * axis[axis_index]
        for start in range(starts.shape[0]):
            points[3 + start, axis_index] = starts[start, axis_index]
        for seed in range(fractions.size):
            points[1 + n_reach + seed, axis_index] = elbow[axis_index] + fractions[seed] * (
                kinematic_hand[axis_index] - elbow[axis_index])
    for point in range(points.shape[0]):
        if not points[point, 2] > 0.1:
            return False, 0, 0, 0, 0, pixels
    for point in range(points.shape[0]):
        pixels[point, 0] = fx * points[point, 0] / points[point, 2] + cx
        pixels[point, 1] = fy * points[point, 1] / points[point, 2] + cy
    if not (0 <= pixels[0, 0] < image_width and 0 <= pixels[0, 1] < image_height):
        return False, 0, 0, 0, 0, pixels
    nearest = points[1, 2]
    low_u, low_v, high_u, high_v = pixels[1, 0], pixels[1, 1], pixels[1, 0], pixels[1, 1]
    for point in range(1, 1 + n_reach):
        nearest = min(nearest, points[point, 2])
        if not (np.isfinite(pixels[point, 0]) and np.isfinite(pixels[point, 1])):
            return False, 0, 0, 0, 0, pixels
        low_u, high_u = min(low_u, pixels[point, 0]), max(high_u, pixels[point, 0])
        low_v, high_v = min(low_v, pixels[point, 1]), max(high_v, pixels[point, 1])
    radius = crop_radius_m * fx / nearest
    low_u, high_u, low_v, high_v = low_u - radius, high_u + radius, low_v - radius, high_v + radius
    if not (np.isfinite(low_u) and np.isfinite(high_u) and np.isfinite(low_v)
            and np.isfinite(high_v)):
        return False, 0, 0, 0, 0, pixels
    body_height, body_width = body_shape
    left = max(int(math.floor(max(low_u, -1.0))) - int(origin_left), 0)
    right = min(int(math.ceil(min(high_u, image_width + 1.0))) + 1 - int(origin_left), body_width)
    top = max(int(math.floor(max(low_v, -1.0))) - int(origin_top), 0)
    bottom = min(int(math.ceil(min(high_v, image_height + 1.0))) + 1 - int(origin_top),
                 body_height)
    return bottom > top and right > left, top, bottom, left, right, pixels


@numba.njit(cache=True, nogil=True)
def arm_hand_kernel(mask: np.ndarray, depth: np.ndarray, raw_depth: np.ndarray,
                    camera: np.ndarray, elbow: np.ndarray, wrist: np.ndarray,
                    axis: np.ndarray, kinematic_hand: np.ndarray, starts: np.ndarray,
                    exclude: np.ndarray, settings: np.ndarray, threshold: np.float32,
                    kernel_steps: np.ndarray):
    """``find_arm_hand`` compiled: (found, rows, cols, depth, hand count, hand depth, u0, v0)."""
    fx, fy, cx, cy = camera[0], camera[1], camera[2], camera[3]
    origin_top, origin_left = camera[6], camera[7]
    fractions = settings[8:]
    empty_rows = np.empty(0, np.int64)
    nothing = (False, empty_rows, empty_rows, np.empty(0, np.float64), 0, np.nan, np.nan, np.nan)
    found, top, bottom, left, right, pixels = _hand_crop(
        mask.shape, camera, elbow, wrist, axis, kinematic_hand, starts, settings)
    if not found:
        return nothing
    n_reach = 2 + starts.shape[0]
    crop_mask = mask[top:bottom, left:right]
    offset_top, offset_left = origin_top + top, origin_left + left
    front = np.zeros((0, 0), np.bool_)
    if not np.isnan(threshold):
        seeds = np.empty((fractions.size, 2), np.int64)
        for seed in range(fractions.size):
            pixel = pixels[1 + n_reach + seed]
            seeds[seed, 0] = np.int64(np.rint(pixel[1])) - np.int64(offset_top)
            seeds[seed, 1] = np.int64(np.rint(pixel[0])) - np.int64(offset_left)
        front = front_connected_to(crop_mask, depth[top:bottom, left:right], threshold, seeds)
    basis = basis_of(axis)
    search = np.array([fx, fy, cx, cy, offset_top, offset_left, camera[8], settings[0],
                       settings[1], settings[2], settings[3], settings[4], settings[5],
                       settings[6]])
    rows, cols, depths, hand_count, hand_depth = hand_kernel(
        raw_depth[top:bottom, left:right], crop_mask, front, basis, wrist, starts, exclude,
        search, kernel_steps)
    if hand_count == 0:
        return True, rows, cols, depths, hand_count, hand_depth, np.nan, np.nan
    # Integer sums are exact: the same as the means.
    u0 = float(cols.sum()) / cols.size + offset_left
    v0 = float(rows.sum()) / rows.size + offset_top
    return True, rows, cols, depths, hand_count, hand_depth, u0, v0


@numba.njit(cache=True, nogil=True)
def _reading_count(depth: np.ndarray, candidates: np.ndarray) -> int:
    """The number of candidate pixels with a reading (counted first, so that the arrays of
    the hand search hold those pixels only, not the whole crop)."""
    count = 0
    for row in range(depth.shape[0]):
        for col in range(depth.shape[1]):
            count += candidates[row, col] & (depth[row, col] > 0)
    return count


@numba.njit(cache=True, nogil=True)
def _projected_pixels(depth: np.ndarray, candidates: np.ndarray, front: np.ndarray,
                      basis: np.ndarray, wrist: np.ndarray, capsules: np.ndarray,
                      settings: np.ndarray):
    """Every candidate pixel of the crop with a reading, back-projected, along and across
    the forearm, and those kept for the mean shift (beyond the wrist cut, within the hand's
    length, outside the excluded parts): (row, col, z, x, y, along, re, im) each (N,), the
    kept pixels' indices, and region B's pixel count and coordinate sums among them."""
    fx, fy, cx, cy = settings[0], settings[1], settings[2], settings[3]
    top, left, wrist_along = settings[4], settings[5], settings[6]
    length, radius, cut = settings[7], settings[8], settings[10]
    height, width = depth.shape
    has_front = front.shape[0] == height and front.shape[1] == width
    capacity = _reading_count(depth, candidates)
    pixel_row = np.empty(capacity, np.int64)
    pixel_col = np.empty(capacity, np.int64)
    pixel_z = np.empty(capacity, np.float64)
    pixel_along = np.empty(capacity, np.float64)
    pixel_re = np.empty(capacity, np.float64)
    pixel_im = np.empty(capacity, np.float64)
    pixel_x = np.empty(capacity, np.float64)
    pixel_y = np.empty(capacity, np.float64)
    kept = np.empty(capacity, np.int64)
    count = 0
    kept_count = 0
    front_count = 0
    front_re = 0.0
    front_im = 0.0
    wrist_re = basis[1, 0] * wrist[0] + basis[1, 1] * wrist[1] + basis[1, 2] * wrist[2]
    wrist_im = basis[2, 0] * wrist[0] + basis[2, 1] * wrist[1] + basis[2, 2] * wrist[2]
    for row in range(height):
        for col in range(width):
            if not candidates[row, col] or not depth[row, col] > 0:
                continue
            z = np.float64(depth[row, col])
            x = (col + (left - cx)) * z / fx
            y = (row + (top - cy)) * z / fy
            pixel_row[count] = row
            pixel_col[count] = col
            pixel_z[count] = z
            pixel_x[count] = x
            pixel_y[count] = y
            along = basis[0, 0] * x + basis[0, 1] * y + basis[0, 2] * z
            re = basis[1, 0] * x + basis[1, 1] * y + basis[1, 2] * z
            im = basis[2, 0] * x + basis[2, 1] * y + basis[2, 2] * z
            pixel_along[count] = along
            pixel_re[count] = re
            pixel_im[count] = im
            beyond = along - wrist_along
            if cut < beyond <= length and not in_capsules(x, y, z, capsules):
                kept[kept_count] = count
                kept_count += 1
                if has_front and front[row, col] and within(re - wrist_re, im - wrist_im,
                                                            radius):
                    front_count += 1
                    front_re += re
                    front_im += im
            count += 1
    return (pixel_row[:count], pixel_col[:count], pixel_z[:count], pixel_x[:count],
            pixel_y[:count], pixel_along[:count], pixel_re[:count], pixel_im[:count],
            kept[:kept_count], front_count, front_re, front_im)


@numba.njit(cache=True, nogil=True)
def hand_kernel(depth: np.ndarray, candidates: np.ndarray, front: np.ndarray,
                basis: np.ndarray, wrist: np.ndarray, starts: np.ndarray,
                capsules: np.ndarray, settings: np.ndarray, kernel_steps: np.ndarray):
    """The hand of one arm's crop: ``find_hand`` compiled, one pass per step over its pixels.

    Returns:
        (rows, cols, depth) of the hand's pixels then its flying pixels, the number of hand
        pixels (0 = no hand), and the hand's robust depth.
    """
    kernel, grow_radius, grow_depth = settings[9], settings[11], settings[12]
    (pixel_row, pixel_col, pixel_z, pixel_x, pixel_y, pixel_along, pixel_re, pixel_im, kept,
     front_count, front_re, front_im) = _projected_pixels(depth, candidates, front, basis,
                                                          wrist, capsules, settings)
    guess_re, guess_im = guesses_across(starts, basis, front_count, front_re, front_im)
    # The kept pixels' coordinates, contiguous for the passes of the mean shift.
    kept_re = np.empty(kept.size, np.float64)
    kept_im = np.empty(kept.size, np.float64)
    kept_z = np.empty(kept.size, np.float64)
    for index in range(kept.size):
        kept_re[index] = pixel_re[kept[index]]
        kept_im[index] = pixel_im[kept[index]]
        kept_z[index] = pixel_z[kept[index]]
    best_count, best_re, best_im, marked_re, marked_im, marked_reach = mean_shift(
        kept_re, kept_im, guess_re, guess_im, kernel, kernel_steps)
    if best_count == 0:
        empty_rows = np.empty(0, np.int64)
        return empty_rows, empty_rows.copy(), np.empty(0, np.float64), 0, np.nan
    hand = grown_hand(kept_re, kept_im, kept_z, best_count, best_re, best_im, marked_re,
                      marked_im, marked_reach, grow_radius, grow_depth)
    hand_pixels = kept[hand]
    hand_count = hand_pixels.size
    hand_depth = robust_depth_of(pixel_z[hand_pixels], HAND_INLIER_M)
    flying = np.empty(0, np.int64)
    if settings[13] > 0.5:
        flying = flying_kernel(depth, pixel_row, pixel_col, pixel_z, pixel_x, pixel_y,
                               pixel_along, pixel_re, pixel_im, pixel_row.size, hand_pixels,
                               hand_depth, best_re, best_im, max(grow_radius, kernel),
                               grow_depth, capsules)
    total = hand_count + flying.size
    rows = np.empty(total, np.int64)
    cols = np.empty(total, np.int64)
    depths = np.empty(total, np.float64)
    for index in range(total):
        pixel = hand_pixels[index] if index < hand_count else flying[index - hand_count]
        rows[index] = pixel_row[pixel]
        cols[index] = pixel_col[pixel]
        depths[index] = pixel_z[pixel]
    return rows, cols, depths, hand_count, hand_depth


@numba.njit(cache=True, nogil=True)
def robust_depth_of(depths: np.ndarray, inlier_m: float) -> float:
    """``robust_depth`` of depths known to be finite and positive (at least one)."""
    middle = np.median(depths)
    total = 0.0
    inliers = 0
    for value in depths:
        if abs(value - middle) <= inlier_m:
            total += value
            inliers += 1
    return total / inliers if inliers else middle


@numba.njit(cache=True, nogil=True)
def flying_kernel(depth, pixel_row, pixel_col, pixel_z, pixel_x, pixel_y, pixel_along,
                  pixel_re, pixel_im, count, hand_pixels, hand_depth, centre_re, centre_im,
                  radius, margin, capsules):
    """The hand's flying pixels: the hand's silhouette the depth lost.

    At a thin hand's silhouette the sensor mixes the hand's depth with what lies behind it;
    those pixels still show the hand but back-project far behind it, out of the cylinder,
    and the centroid moves along the hand. A pixel next to the hand (8-connected), behind
    it in depth, outside the excluded parts, whose ray at the hand's depth falls inside the
    hand's cylinder, is one of them; the depth is mixed per pixel, so none has a neighbour
    of its own depth, and it lies between its neighbours in depth, clear of both.
    """
    height, width = depth.shape
    is_hand = np.zeros((height, width), np.bool_)
    lowest = np.inf
    highest = -np.inf
    # Beside the hand: a hand pixel among the 8 neighbours (a pixel without is never one).
    beside = np.zeros((height, width), np.bool_)
    for pixel in hand_pixels:
        is_hand[pixel_row[pixel], pixel_col[pixel]] = True
        lowest = min(lowest, pixel_along[pixel])
        highest = max(highest, pixel_along[pixel])
        for around_row in range(max(pixel_row[pixel] - 1, 0), min(pixel_row[pixel] + 2, height)):
            for around_col in range(max(pixel_col[pixel] - 1, 0),
                                    min(pixel_col[pixel] + 2, width)):
                beside[around_row, around_col] = True
    found = np.empty(count, np.int64)
    found_count = 0
    for pixel in range(count):
        own = pixel_z[pixel]
        row, col = pixel_row[pixel], pixel_col[pixel]
        if not beside[row, col] or is_hand[row, col] or not own > hand_depth + margin:
            continue
        if not _mixed_beside_hand(depth, is_hand, row, col, own, margin):
            continue
        # The same ray at the hand's depth, within the hand's extent along the forearm (a
        # mixed pixel past the fingertips shows what lies beyond the hand) and its cylinder.
        scale = hand_depth / own
        along = pixel_along[pixel] * scale
        if not (lowest - _FLYING_MARGIN_M <= along <= highest + _FLYING_MARGIN_M):
            continue
        if math.hypot(pixel_re[pixel] * scale - centre_re,
                      pixel_im[pixel] * scale - centre_im) > radius:
            continue
        if in_capsules(pixel_x[pixel], pixel_y[pixel], own, capsules):
            continue
        found[found_count] = pixel
        found_count += 1
    return found[:found_count]


@numba.njit(cache=True, nogil=True)
def _mixed_beside_hand(depth: np.ndarray, is_hand: np.ndarray, row: int, col: int,
                       own: float, margin: float) -> bool:
    """Whether the pixel's depth ``own`` looks mixed beside the hand: a hand pixel among its
    8 neighbours, none of them within ``margin`` of its depth, and it lies between its
    nearest and farthest neighbour in depth, clear of both by ``margin``."""
    height, width = depth.shape
    near = False
    nearest = np.float32(depth[row, col])
    farthest = nearest
    twin = False
    for row_step in range(-1, 2):
        for col_step in range(-1, 2):
            if row_step == 0 and col_step == 0:
                continue
            around_row, around_col = row + row_step, col + col_step
            reading = np.float32(0.0)
            if 0 <= around_row < height and 0 <= around_col < width:
                reading = depth[around_row, around_col]
                near = near or is_hand[around_row, around_col]
            if reading > 0:
                nearest = min(nearest, reading)
            farthest = max(farthest, reading)
            twin = twin or abs(reading - own) <= margin
    return near and not twin and own > nearest + margin and own < farthest - margin


@numba.njit(cache=True, nogil=True)
def basis_of(axis: np.ndarray) -> np.ndarray:
    """(3, 3) rows: the forearm's direction as given, and two unit vectors across it,
    orthogonal to it and each other (crossed with the coordinate axis least aligned with
    the forearm)."""
    basis = np.empty((3, 3))
    x, y, z = axis[0], axis[1], axis[2]
    basis[0, 0], basis[0, 1], basis[0, 2] = x, y, z
    norm = math.sqrt(x * x + y * y + z * z)
    x, y, z = x / norm, y / norm, z / norm
    if abs(x) <= abs(y) and abs(x) <= abs(z):
        first_x, first_y, first_z = 0.0, z, -y
    elif abs(y) <= abs(z):
        first_x, first_y, first_z = -z, 0.0, x
    else:
        first_x, first_y, first_z = y, -x, 0.0
    length = math.sqrt(first_x ** 2 + first_y ** 2 + first_z ** 2)
    first_x, first_y, first_z = first_x / length, first_y / length, first_z / length
    basis[1, 0], basis[1, 1], basis[1, 2] = first_x, first_y, first_z
    basis[2, 0] = y * first_z - z * first_y
    basis[2, 1] = z * first_x - x * first_z
    basis[2, 2] = x * first_y - y * first_x
    return basis
