"""One sweep point on a Dask worker: run (or resume) its case in its own folder, and say how it went.

A point's folder is a normal results folder of ``millsim run`` (``summary.json`` and the rest), so any point can
be opened, plotted or resumed on its own. A point is done when its ``point.json`` (written last) exists; a point
stopped halfway goes on from its checkpoint; a point that failed leaves ``error.json``.
"""

from __future__ import annotations

import json
import time
import traceback
from pathlib import Path

DONE, FAILED, PENDING = "done", "failed", "pending"


def point_status(folder):
    """"done", "failed" or "pending" (not run, or stopped halfway: its checkpoint is kept)."""
    folder = Path(folder)
    if (folder / "point.json").is_file():
        return DONE
    if (folder / "error.json").is_file():
        return FAILED
    return PENDING


def run_point(case, folder, numba_threads=None):
    """Run ``case`` into ``folder`` (resuming its checkpoint if one is there) with ``numba_threads`` threads;
    returns ``{"status": ..., "wall_s": ...}``. An error is written to ``folder/error.json`` and returned, not
    raised, so that one failed point does not stop the others."""
    from millsim.io.atomic import write_json_atomic
    from millsim.run import MillRun

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "error.json").unlink(missing_ok=True)
    (folder / "point.json").unlink(missing_ok=True)
    t0 = time.perf_counter()
    try:
        if numba_threads:
            import numba

            numba.set_num_threads(min(int(numba_threads), numba.config.NUMBA_NUM_THREADS))
        if (folder / "checkpoint.pkl").is_file():
            run = MillRun.resume(folder)
            if run.case.resolved_toml() != case.resolved_toml():
                raise RuntimeError(f"{folder / 'checkpoint.pkl'} is a checkpoint of another case than this point's; "
                                   f"remove the folder to run the point afresh")
        else:
            run = MillRun(case, folder)
        run.advance()
    except Exception as err:  # any failure of one point is that point's result
        write_json_atomic(folder / "error.json", {"error": type(err).__name__, "message": str(err),
                                                  "traceback": traceback.format_exc()})
        return {"status": FAILED, "error": f"{type(err).__name__}: {err}", "wall_s": time.perf_counter() - t0}
    outcome = {"status": DONE, "wall_s": time.perf_counter() - t0}
    write_json_atomic(folder / "point.json", outcome)
    return outcome


def _flatten(prefix, value, out):
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, out)
    elif isinstance(value, (int, float, str, bool)) or value is None:
        out[prefix] = value


# the outputs of a point, from summary.json (dotted keys reach into its dicts), then breakage_summary.json
SUMMARY_OUTPUTS = ("net_power_kw", "net_power_kw_stderr", "net_power_w_per_m", "drive_input_power_kw",
                   "toe_angle_deg", "shoulder_angle_deg", "energy_balance", "collision_frequency_per_s",
                   "E80_total_j", "speed_fraction_critical", "ball_filling", "ore_filling", "n_particles",
                   "seed", "numba_threads", "simulated_s", "warmup_s", "wall_s")
BREAKAGE_OUTPUTS = ("qualified_mass_kg", "fines_kg", "breakage_events", "damage_events",
                    "mass_balance_relative_error")


def point_outputs(folder):
    """The key outputs of a finished point as a flat dict (``collision_frequency_per_s.ball-ball``, ...)."""
    folder = Path(folder)
    summary = json.loads((folder / "summary.json").read_text())
    out = {}
    for key in SUMMARY_OUTPUTS:
        if key in summary:
            _flatten(key, summary[key], out)
    breakage = folder / "breakage_summary.json"
    if breakage.is_file():
        b = json.loads(breakage.read_text())
        for key in BREAKAGE_OUTPUTS:
            if key in b:
                _flatten(f"breakage.{key}", b[key], out)
    return out


def point_error(folder):
    """The one-line error of a failed point."""
    data = json.loads((Path(folder) / "error.json").read_text())
    return f"{data['error']}: {data['message']}"
