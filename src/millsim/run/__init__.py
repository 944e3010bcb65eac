"""Running mill cases from Python: the protocol, the run object, observers and results.

    from millsim.case import load_case
    from millsim.run import run_case

    case = load_case("examples/lab_ball_mill.toml").with_overrides({"operation.speed": "80 %Nc"})
    result = run_case(case, output="results/80")
    print(result.summary["net_power_kw"])

``millsim run`` is this layer with a progress display and exit codes.
"""

from millsim.run.mill_run import MillRun, run_case
from millsim.run.observers import PlainTextObserver, RunObserver
from millsim.run.protocol import Phase, Record, Settle, Tail, WarmUp, default_protocol
from millsim.run.result import ChargeSnapshot, RunResult, RunSummary

__all__ = ["ChargeSnapshot", "MillRun", "Phase", "PlainTextObserver", "Record", "RunObserver", "RunResult",
           "RunSummary", "Settle", "Tail", "WarmUp", "default_protocol", "run_case"]
