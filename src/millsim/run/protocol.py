"""The phases of a mill run: settle, warm-up (with the drum's spin-up), record, tail.

A protocol is a list of phases run in order by :class:`~millsim.run.MillRun`. Each phase says how
many steps it wants when it begins (:meth:`Phase.begin`), may end early after any chunk of steps
(:meth:`Phase.after_chunk`), and hands what it made to the run when it ends (:meth:`Phase.end`).
Phases hold their settings; what they measure lives on the run, so that a checkpoint of the run
holds everything.
"""

from __future__ import annotations

from dataclasses import dataclass

from millsim._validation import InputError


def time_step(sim):
    """The simulation's time step (s), setting the engine up first if it is not yet."""
    sim.run(steps=0)
    return sim.time_step


class Phase:
    """One part of a run's protocol (override :meth:`begin`; the others default to "nothing")."""

    name = "phase"

    def begin(self, run):
        """Start the phase; returns the number of steps it wants."""
        raise NotImplementedError

    def after_chunk(self, run):
        """Called after each chunk of steps; True ends the phase now."""
        return False

    def end(self, run):
        """The phase's steps are done."""


@dataclass
class Settle(Phase):
    """The charge settles at rest under gravity for ``duration_s``; starts at t = 0, ends with the drum still."""

    duration_s: float
    name = "settle"

    def begin(self, run):
        return int(round(self.duration_s / time_step(run.simulation)))


@dataclass
class WarmUp(Phase):
    """The drum starts (its speed ramped from rest over ``spin_up_s``) and turns until the charge is steady.

    Fixed (``duration_s``): ends ``duration_s`` after the start of rotation. Automatic (``duration_s``
    None): ends when the centre of mass and the power are steady (:func:`~millsim.mill.charge_motion.warmed_up`:
    three half-revolution windows within 1 % of D and 5 % of the power), or at ``max_s``. The run's
    ``warmup_s`` and ``warmup_steady`` say which.
    """

    duration_s: float | None
    max_s: float
    spin_up_s: float
    name = "warm-up"

    def begin(self, run):
        run.model.start_rotation(self.spin_up_s)
        run.rotation_started_at = run.simulation.time
        return int(round((self.max_s if self.duration_s is None else self.duration_s) / time_step(run.simulation)))

    def after_chunk(self, run):
        if self.duration_s is not None:
            return False
        from millsim.mill.charge_motion import warmed_up

        p = run.power
        if warmed_up(p.time, p.com, p.power_w, run.rotation_started_at + self.spin_up_s, run.period / 2,
                     0.01 * run.case.mill.diameter):
            run.warmup_steady = True
            return True
        return False

    def end(self, run):
        run.warmup_s = run.simulation.time - run.rotation_started_at
        if self.duration_s is None:
            run.say("info", f"warm-up: steady after {run.warmup_s:.2f} s of rotation" if run.warmup_steady else
                    f"warm-up: not steady after {run.warmup_s:.2f} s of rotation (run.warmup_max); collecting from "
                    f"here anyway")


@dataclass
class Record(Phase):
    """Collision energy spectra, the charge shape (toe and shoulder) and the mean velocity field over whole
    revolutions from the phase's start, as many as end by ``end_time_s`` (s of simulated time; one
    part-revolution batch when less than a revolution is left). Ends with the last whole batch; the power of
    the result is averaged from the phase's start."""

    end_time_s: float
    name = "record"

    def begin(self, run):
        from millsim.mill.charge_motion import ChargeShape, VelocityField
        from millsim.spectra import SpectraRecorder

        case, sim = run.case, run.simulation
        run.record_started_at = sim.time
        left = self.end_time_s - sim.time
        run.n_rev, run.batch = int(left / run.period + 1e-9), run.period
        if run.n_rev < 1:
            if not left > 0:
                raise InputError(f"the record phase starts at t = {sim.time:.6g} s, at or after its end "
                                 f"({self.end_time_s:.6g} s): lengthen run.simulated")
            run.batch, run.n_rev = left, 1
            run.say("note", f"{left:.3g} s after the warm-up is less than one revolution ({run.period:.3g} s); "
                            f"the spectra cover that part-revolution only")
        d_max = float(2 * sim.state.radius.max())
        r_tips = case.mill.diameter / 2 - (case.liner.height if case.liner.type in ("lifters", "wave") else 0.0)
        run.shape = ChargeShape(max(0.0, r_tips - 2 * d_max), case.mill.diameter / 2,
                                clockwise=case.operation.direction == "clockwise")
        every = min(0.05, run.period / 20)
        sim.attach(run.shape, every=every)
        run.velocity = VelocityField(case.mill.diameter / 2, run.model.length, n=40)
        sim.attach(run.velocity, every=every)
        store = run.output / "events.h5" if case.run.record_events and run.output is not None else None
        size_classes = None
        if run.model.breakage is not None:  # the classes reach down to the smallest fragment that may appear
            from millsim.spectra.batcher import default_size_classes

            d = 2 * sim.state.radius
            size_classes = default_size_classes([d.min(), d.max(), run.model.breakage.settings.min_fragment_size_m])
        split_moduli = {m: mat.split_modulus for m, mat in case.materials.items() if m in sim.materials.materials}
        run.recorder = SpectraRecorder(sim, run.batch, mill_radius=case.mill.diameter / 2, store=store,
                                       size_classes=size_classes, split_moduli=split_moduli,
                                       attrs=dict(case=case.name, case_hash=run.case_hash, seed=case.run.seed))
        return run.recorder.steps_for_batches(run.n_rev)

    def end(self, run):
        run.spectra = run.recorder.finish()
        run.recorder = None
        run.simulation.detach(run.shape)
        run.simulation.detach(run.velocity)


@dataclass
class Hold(Phase):
    """The mill turns on until ``end_time_s`` (s of simulated time), nothing collected but the power trace: the
    charge finds its motion again after a change."""

    end_time_s: float
    name = "hold"

    def begin(self, run):
        sim = run.simulation
        return max(0, int(round((self.end_time_s - sim.time) / time_step(sim))))


@dataclass
class Tail(Hold):
    """Whatever is left of the run after the last whole revolution recorded, until ``end_time_s``."""

    name = "tail"


def default_protocol(case, start_time=0.0, rotating=False):
    """The protocol of ``case.run`` from ``start_time`` (s): settle, warm-up (fixed or automatic, with the
    spin-up), record, tail. A charge already ``rotating`` (a run continued from a snapshot of a turning mill)
    skips the settling and the spin-up, and ``run.simulated`` counts from ``start_time``."""
    rs = case.run
    auto = rs.warmup == "auto"
    warm = WarmUp(None if auto else rs.warmup, rs.warmup_max, 0.0 if rotating else case.spin_up_time())
    end = start_time + rs.simulated + (0.0 if rotating else rs.settle)
    return ([] if rotating else [Settle(rs.settle)]) + [warm, Record(end), Tail(end)]
