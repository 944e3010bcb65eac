"""A calibration: the virtual test run at coefficients chosen by the bracketed search, in parallel on Dask, until
it reproduces the measured value; the calibrated materials and contacts written as a case-file fragment."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from millsim.calibration.search import bracketed_search
from millsim.calibration.virtual_tests import SOUGHT


def run_virtual_test(test, materials, numba_threads=None):
    """One run of ``test`` with ``materials`` (the task a Dask worker runs); returns its result."""
    if numba_threads:
        import numba

        numba.set_num_threads(min(int(numba_threads), numba.config.NUMBA_NUM_THREADS))
    return test.run(materials)


@dataclass
class CalibrationResult:
    """The search (:class:`~millsim.calibration.search.SearchResult`), the check run at the coefficient found,
    and the calibrated materials."""

    spec: object
    search: object
    check: object
    materials: object

    @property
    def sought(self):
        return SOUGHT[self.spec.test.kind]

    def summary(self):
        import millsim

        test, s = self.spec.test, self.search
        unit = self.check.unit
        return {"kind": test.kind, "pair": list(test.pair), "coefficient": self.sought, "value": s.coefficient,
                "bracket": list(s.bracket), "tolerance": s.tolerance, "measured": s.target, "unit": unit,
                "check_run_output": self.check.value, "runs": s.n_runs, "rounds": s.rounds,
                "evaluations": [{"coefficient": x, "output": y} for x, y in s.runs],
                "millsim_version": millsim.__version__}

    def case_fragment(self):
        """TOML for a case file: the materials, and every contact pair with the calibrated coefficient."""
        from millsim.case.quantities import format_quantity

        lines = [f"# calibrated by millsim calibrate ({self.spec.test.kind}): {self.sought} of "
                 f"{' - '.join(self.spec.test.pair)} = {self.search.coefficient:.4f} "
                 f"(measured {self.search.target:g} {self.check.unit})", ""]
        for name, (rho, youngs, nu) in self.materials.materials.items():
            lines += [f"[materials.{name}]", f'density = "{format_quantity(rho, "kg/m3")}"',
                      f'youngs_modulus = "{format_quantity(youngs, "Pa")}"', f"poisson_ratio = {nu!r}", ""]
        for (a, b), p in self.materials.pairs.items():
            lines += ["[[contacts]]", f'pair = ["{a}", "{b}"]', f"restitution = {p['restitution']:.6g}",
                      f"friction = {p['friction']:.6g}", f"rolling_friction = {p.get('rolling_friction', 0.0):.6g}",
                      ""]
        return "\n".join(lines)

    def to_folder(self, folder):
        from millsim.io.atomic import write_json_atomic, write_text_atomic
        from millsim.plots.calibration import plot_calibration

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        write_json_atomic(folder / "calibration.json", self.summary())
        write_text_atomic(folder / "calibrated.toml", self.case_fragment())
        plot_calibration(self, folder / "calibration.png")
        return folder


def calibrate(spec, materials, output=None, client=None, on_round=None):
    """Find the coefficient of ``spec`` (a :class:`~millsim.calibration.spec.CalibrationSpec`) that reproduces
    its measured value; the runs of each round go to Dask in parallel (``client``, else ``spec.cluster``).
    Writes ``calibration.json``, ``calibrated.toml`` and ``calibration.png`` to ``output``."""
    from millsim.sweep.cluster import sweep_client

    test, target, sought = spec.virtual_test(), spec.measured_value(), SOUGHT[spec.test.kind]
    pair = spec.test.pair
    per_round = spec.test.runs_per_round
    with sweep_client(spec.cluster, per_round or 2, client=client) as (dask_client, threads):
        workers = len(dask_client.scheduler_info().get("workers", {})) or 1
        per_round = per_round or max(1, workers)

        def evaluate(xs):
            futures = dask_client.map(run_virtual_test, [test] * len(xs),
                                      [materials.with_coefficient(pair, sought, x) for x in xs],
                                      [threads] * len(xs), pure=False)
            values = [f.result().value for f in futures]
            if on_round is not None:
                on_round(list(zip(xs, values)))
            return values

        search = bracketed_search(evaluate, spec.test.low, spec.test.high, target, spec.test.tolerance,
                                  per_round=per_round, name=f"{sought} of {'-'.join(pair)}",
                                  output=f"{test.output} ({test.unit})")
        calibrated = materials.with_coefficient(pair, sought, search.coefficient)
        check = dask_client.submit(run_virtual_test, test, calibrated, threads, pure=False).result()
    result = CalibrationResult(spec, search, check, calibrated)
    if output is not None:
        result.to_folder(output)
    return result
