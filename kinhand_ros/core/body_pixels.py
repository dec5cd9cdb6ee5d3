"""The compiled pixel passes of step 1 (``body_region``): the body's index mask, its masked
readings and their metres.

They run once per body on its crop, or on the box around its pixels. The masking and the
metres read row views and choose per pixel instead of branching around it, so their loops
vectorize where the rows are contiguous (a whole image's rows are; a crop's or a decimated
image's are not, and those run element by element).
"""

from typing import Optional

import numba
import numpy as np


def index_mask(index_crop: np.ndarray, value: int, mask: Optional[np.ndarray] = None
               ) -> tuple[np.ndarray, int, int, int, int]:
    """The body's pixels in its crop of the body index map.

    Args:
        index_crop: (h, w) the crop of the body index map.
        value: the body's index value.
        mask: (h, w) bool, C-contiguous, written over (a reused buffer); a new array when
            None.

    Returns:
        (mask, left, top, width, height): the (h, w) bool pixels equal to ``value`` and
        their bounding rectangle as ``cv2.boundingRect`` gives it (all 0 when none).
    """
    if mask is None:
        mask = np.empty(index_crop.shape, dtype=np.bool_)
    return (mask, *_index_mask_into(index_crop, value, mask))


@numba.njit(cache=True, nogil=True)
def _index_mask_into(index_crop: np.ndarray, value: int,
                     mask: np.ndarray) -> tuple[int, int, int, int]:
    """``index_mask`` into ``mask``: (left, top, width, height)."""
    height, width = index_crop.shape
    columns = np.zeros(width, np.uint8)     # the columns holding a pixel: no branch per pixel
    top, bottom = height, -1
    for row in range(height):
        found = np.uint8(0)
        for col in range(width):
            inside = np.uint8(index_crop[row, col] == value)
            mask[row, col] = inside
            columns[col] |= inside
            found |= inside
        if found:
            top = min(top, row)
            bottom = row
    if bottom < 0:
        return 0, 0, 0, 0
    left, right = np.argmax(columns), width - 1 - np.argmax(columns[::-1])
    return left, top, right - left + 1, bottom - top + 1


@numba.njit(cache=True, nogil=True)
def masked_box(readings: np.ndarray, origin_top: int, origin_left: int, mask: np.ndarray,
               top: int, left: int, bottom: int, right: int) -> np.ndarray:
    """The readings of the body's pixels in a box of its crop, 0 elsewhere.

    Args:
        readings: the depth readings holding the crop at (``origin_top``, ``origin_left``):
            the whole image, or the crop itself at (0, 0).
        origin_top: the crop's first row in ``readings``.
        origin_left: the crop's first column in ``readings``.
        mask: (h, w) bool body pixels of the crop; those without a reading (0) leave it, in
            place.
        top: the box's first row, in crop coordinates.
        left: the box's first column.
        bottom: the box's end row (clipped to the crop).
        right: the box's end column (clipped to the crop).

    Returns:
        (bottom - top, right - left) the body's readings in the box, 0 off the body.
    """
    bottom = min(bottom, mask.shape[0])
    right = min(right, mask.shape[1])
    height, width = bottom - top, right - left
    masked = np.empty((height, width), readings.dtype)
    first_col = origin_left + left
    for row in range(height):
        # Row views and no branch per pixel (a reading times 0 or 1): the loop vectorizes.
        line = readings[origin_top + top + row, first_col:first_col + width]
        body, out = mask[top + row, left:right], masked[row]
        for col in range(width):
            reading = line[col]
            keep = body[col] & (reading > 0)
            out[col] = reading * keep
            body[col] = keep
    return masked


def to_metres(filtered: np.ndarray, masked: np.ndarray, mask: np.ndarray, top: int,
              left: int, unit: np.float32, metres: Optional[np.ndarray] = None,
              raw_metres: Optional[np.ndarray] = None) -> tuple[np.ndarray, np.ndarray]:
    """The crop's filtered and raw depth in metres.

    Args:
        filtered: the median filter of ``masked``.
        masked: ``masked_box``'s readings of the box at (``top``, ``left``) of the crop.
        mask: (h, w) bool body pixels of the crop.
        top: the box's first row in the crop.
        left: the box's first column.
        unit: metres per reading.
        metres: (h, w) float32, C-contiguous, written over (a reused buffer); a new array
            when None.
        raw_metres: the same for the raw depth.

    Returns:
        (metres, raw_metres), (h, w) float32: the filter's value on the body where it found
        one and the body's own reading elsewhere on it, and the reading itself; 0 off the
        body.
    """
    if metres is None:
        metres = np.empty(mask.shape, dtype=np.float32)
    if raw_metres is None:
        raw_metres = np.empty(mask.shape, dtype=np.float32)
    _to_metres_into(filtered, masked, mask, top, left, unit, metres, raw_metres)
    return metres, raw_metres


@numba.njit(cache=True, nogil=True)
def _to_metres_into(filtered: np.ndarray, masked: np.ndarray, mask: np.ndarray, top: int,
                    left: int, unit: np.float32, metres: np.ndarray,
                    raw_metres: np.ndarray) -> None:
    """``to_metres`` into ``metres`` and ``raw_metres``, every pixel of them written."""
    height, width = masked.shape
    zero = np.float32(0.0)
    # Outside the box there is no body pixel: 0.
    metres[:top] = zero
    raw_metres[:top] = zero
    metres[top + height:] = zero
    raw_metres[top + height:] = zero
    for row in range(height):
        metres[top + row, :left] = zero
        raw_metres[top + row, :left] = zero
        metres[top + row, left + width:] = zero
        raw_metres[top + row, left + width:] = zero
        # Row views, and a choice per pixel rather than a branch around it.
        columns = slice(left, left + width)
        body, filtered_row, readings = mask[top + row, columns], filtered[row], masked[row]
        out, raw_out = metres[top + row, columns], raw_metres[top + row, columns]
        for col in range(width):
            reading = readings[col]
            value = filtered_row[col]
            value = value if value > 0 else reading
            # Off the body both stay 0 (``masked`` holds no reading there).
            out[col] = np.float32(value) * unit if body[col] else zero
            raw_out[col] = np.float32(reading) * unit if body[col] else zero


class RegionBuffers:
    """Arrays reused for one body's region after another, so a frame does not allocate them.

    Near bodies' crops are a few hundred kilobytes an array: allocated and freed body after
    body, the C allocator hands such blocks back to the system and every new one costs its
    page faults (about 10% of a six-body frame at 512x424 and 640x576). A region made from
    them is only valid until the next body's region is made from the same buffers.
    """

    def __init__(self) -> None:
        """Create empty buffers (each grows to the largest crop asked for)."""
        self._flat: dict[str, np.ndarray] = {}

    def take(self, name: str, shape: tuple[int, int], dtype: type) -> np.ndarray:
        """A C-contiguous (h, w) array of ``dtype`` for ``name``, its content undefined."""
        size = shape[0] * shape[1]
        flat = self._flat.get(name)
        if flat is None or flat.size < size:
            flat = self._flat[name] = np.empty(size, dtype=dtype)
        return flat[:size].reshape(shape)


def warm_up() -> None:
    """Compile the passes (or load them from numba's cache) for every layout and depth type:
    a whole image or a crop of it (a strided view), uint16 readings or converted float32."""
    image_index = np.zeros((6, 6), dtype=np.uint8)
    for index in (image_index, image_index[1:5, 1:5]):
        index_mask(index, 0)
    image = np.ones((6, 6), dtype=np.uint16)
    for raw in (image, image[1:5, 1:5], np.ones((4, 4), dtype=np.float32)):
        mask = np.ones(raw.shape, dtype=bool)
        masked = masked_box(raw, 0, 0, mask, 0, 0, 4, 4)
        to_metres(masked, masked, mask, 0, 0, np.float32(0.001))
