"""freeze_startup_heap: the objects of start-up leave the collector's full passes."""

from __future__ import annotations

import gc

from solo_msgs_py.spinning import freeze_startup_heap


def test_the_start_up_heap_is_frozen_out_of_the_collections():
    ballast = [{"n": i, "refs": [i]} for i in range(50_000)]  # a node's start-up heap
    try:
        freeze_startup_heap()
        assert gc.get_freeze_count() >= len(ballast)
        # What a full collection still walks: the objects made after the freeze only.
        tracked = {id(obj) for obj in gc.get_objects()}
        assert not any(id(item) in tracked for item in ballast[::1000])
        fresh = [[1]]  # (a list is always tracked; a dict of atoms may not be)
        assert id(fresh[0]) in {id(obj) for obj in gc.get_objects()}
    finally:
        gc.unfreeze()
        del ballast
