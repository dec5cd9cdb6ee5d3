"""The node's cyclic garbage collection, done between frames instead of inside them.

CPython collects when the count of new container objects crosses ``gc.get_threshold()``,
inside whichever call allocates: in the node that is mostly a frame's core and outputs,
where a young collection costs about 0.1 ms and a middle one about 1 ms of that frame's
latency. ``collect_between_frames`` runs the collection that is about due once a frame's
outputs are out, so the allocator's own trigger is seldom reached. It collects the same
generations CPython would (the middle one every ``threshold1`` young collections, the old
one every ``threshold2`` middle ones); it never collects more often than they fill up. The
old one is collected without CPython's long-lived-ratio check (Python cannot read it): that
stays cheap because the node freezes everything built at start-up (``gc.freeze`` in
``node.main``), so a full pass scans only what the frames left, well under a millisecond
where it scanned some 128,000 start-up objects in about 60 ms before the freeze.
"""

import gc

# A young collection runs once the young generation is this share of its threshold.
YOUNG_SHARE = 0.5


def due_generation() -> int:
    """The generation to collect now (0, 1 or 2), or -1 when none is close to due."""
    young, middle, old = gc.get_count()
    threshold_young, threshold_middle, threshold_old = gc.get_threshold()
    if threshold_young <= 0 or young < threshold_young * YOUNG_SHARE:
        return -1
    if old > threshold_old:
        return 2
    return 1 if middle > threshold_middle else 0


def collect_between_frames() -> int:
    """Collect the generation that is about due (see ``due_generation``).

    Returns:
        The generation collected, or -1 when nothing was due (or collection is disabled).
    """
    generation = due_generation() if gc.isenabled() else -1
    if generation >= 0:
        gc.collect(generation)
    return generation
