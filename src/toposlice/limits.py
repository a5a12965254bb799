"""Documented limits: work and input that toposlice refuses before it takes the memory or time.

Each limit is a module constant; a :class:`~toposlice.errors.LimitError` names the file, the
limit and how to raise it where that is possible. They are far above real inputs (a 512×512×1000
CT label map is 0.26 G voxels; the largest RTSTRUCT at hand has 0.1 M points).
"""

from __future__ import annotations

#: Voxels a label volume may declare (I × J × K).
MAX_VOXELS = 2_000_000_000
#: Bytes the voxel data of a label volume may take once read.
MAX_VOLUME_BYTES = 4 * 2**30
#: Voxels of a mask written by ``Reconstruction.mask`` / ``--mask`` (one byte each).
MAX_MASK_VOXELS = 1_000_000_000
#: Bytes of a text input read whole (JSON stacks, topology files, CSL).
MAX_TEXT_BYTES = 512 * 2**20
#: Bytes that the compressed arrays of one VTK XML file may inflate to.
MAX_INFLATED_BYTES = 2 * 2**30
#: Points of one contour stack (all contours of all slices).
MAX_POINTS = 20_000_000
#: Points of one contour (a longer one is refused: resample it). Tiling two contours takes
#: time in proportion to the product of their lengths.
MAX_CONTOUR_POINTS = 20_000
#: Contours of one slice.
MAX_SLICE_CONTOURS = 5_000
#: Depth of nesting of a JSON document.
MAX_JSON_DEPTH = 64
#: Candidates a ranking may return at once (``k``, ``--top``).
MAX_TOP = 100_000


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity where the system has one)."""
    import os

    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def thread_count() -> int:
    """The threads toposlice's own pools use: ``RAYON_NUM_THREADS`` when it is set (the core's
    pool follows it too; a batch worker sets it to 1), else :func:`usable_cores`."""
    import os

    env = os.environ.get("RAYON_NUM_THREADS", "").strip()
    if env.isdigit() and int(env) > 0:
        return int(env)
    return usable_cores()
