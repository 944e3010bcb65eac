"""Cold compile time of the engine, kernel by kernel: what the first run on a fresh machine (and the first
engine test of a clean checkout) waits for.

    python benchmarks/compile_time.py            # case S of the drum-slice benchmark, one step

Numba compiles into an empty cache folder of its own (NUMBA_CACHE_DIR is set before numba is imported), so
the cache in the source tree is neither used nor touched. Prints the total and the compile time of each
dispatcher (a kernel's time includes that of the kernels it calls and compiles first); the last line is one
JSON object.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from pathlib import Path


def main():
    with tempfile.TemporaryDirectory(prefix="millsim-numba-cache-") as cache:
        os.environ["NUMBA_CACHE_DIR"] = cache
        from numba.core import event

        recorder = event.RecordingListener()
        event.register("numba:compile", recorder)
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import drum_slice

        t0 = time.perf_counter()
        sim, _, _ = drum_slice.build("S")
        sim.run(steps=1)
        total = time.perf_counter() - t0
    started, seconds = {}, {}
    for stamp, ev in recorder.buffer:
        name = getattr(ev.data.get("dispatcher"), "py_func", None)
        key = (getattr(name, "__module__", "?") + "." + getattr(name, "__qualname__", "?"), str(ev.data.get("args")))
        if ev.is_start:
            started[key] = stamp
        else:
            seconds[key[0]] = seconds.get(key[0], 0.0) + stamp - started.pop(key, stamp)
    ranked = sorted(seconds.items(), key=lambda kv: -kv[1])
    for name, s in ranked[:15]:
        print(f"{s:8.1f} s  {name}")
    print(json.dumps({"total_s": round(total, 1), "kernels_s": {k: round(v, 1) for k, v in ranked}}))


if __name__ == "__main__":
    main()
