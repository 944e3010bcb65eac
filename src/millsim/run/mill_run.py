"""A mill case run through its protocol: advance, checkpoint, resume, and return a result."""

from __future__ import annotations

import hashlib
import math
import time
from pathlib import Path

import numpy as np

from millsim._validation import InputError
from millsim.bodies import BALL, body_type
from millsim.run.observers import RunObserver
from millsim.run.protocol import Hold, Record, Tail, default_protocol, time_step
from millsim.run.result import ChargeSnapshot, RunResult, RunSummary
from millsim.run.snapshot import read_snapshot, write_snapshot

CHUNK_S = 0.1  # simulated seconds between observer calls and checkpoint tests


class MillRun:
    """A mill case on its way through a protocol (settle, warm-up, record, tail by default).

    ``MillRun(case)`` builds the mill (:func:`~millsim.case.build_mill`) unless a built ``model`` is given, and
    takes the protocol of ``case.run`` (:func:`~millsim.run.protocol.default_protocol`) unless one is given.
    With an ``output`` folder it writes ``case.toml`` at once, ParaView frames while it runs, checkpoints every
    ``run.checkpoint_every`` of simulated time, and the results folder when it finishes.

    Order of work. At construction the power logger (every ``run.power_every``) and the ParaView writer
    (every ``run.vtk_every``, with an output folder) are attached to the simulation. :meth:`advance` then,
    for each phase left:

    1. ``phase.begin(run)`` sets the phase up (the warm-up starts the drum, the record phase attaches the
       charge-shape, velocity-field and spectra loggers) and says how many steps it wants;
    2. the steps run in chunks of about 0.1 s of simulated time (``Simulation.run``: within a chunk the
       engine calls each logger at the end of the step its interval falls on, and tests stability every
       200 steps); after each chunk, in this order: ``phase.after_chunk(run)`` (True ends the phase: the
       automatic warm-up), the observer's progress, a checkpoint when one is due, and the stop test of
       ``advance(until=...)``;
    3. ``phase.end(run)`` (the warm-up records its length, the record phase closes the spectra).

    When the last phase ends the result is made (:meth:`result`), written to the output folder, and the
    checkpoint removed. A checkpoint holds the whole run (the simulation, loggers, phase, steps left),
    so a resumed run takes the same steps and ends with the same numbers as one never stopped.
    """

    def __init__(self, case, output=None, *, model=None, protocol=None, observer=None, case_file=None):
        from millsim.case import build_mill
        from millsim.mill import PowerLogger

        self.case = case
        self.case_file = case_file or "(python)"
        self.model = model if model is not None else build_mill(case)
        self.protocol = list(protocol) if protocol is not None else default_protocol(case)
        self.output = Path(output) if output is not None else None
        self.observer = observer or RunObserver()
        rs = case.run
        sim = self.model.sim
        sim.events.keep = False  # the recorder bins collisions as they come: memory does not grow with time
        self.power = PowerLogger(self.model.drum_walls)
        sim.attach(self.power, every=rs.power_every)
        if rs.vtk_every and self.output is not None:
            from millsim.io import VTKFrameWriter

            sim.attach(VTKFrameWriter(self.output / "vtk"), every=rs.vtk_every)
        self.period = 2 * math.pi / abs(case.angular_speed())
        self.case_hash = hashlib.sha256(case.resolved_toml().encode()).hexdigest()[:16]
        if self.output is not None:
            from millsim.io.atomic import write_text_atomic

            self.output.mkdir(parents=True, exist_ok=True)
            write_text_atomic(self.output / "case.toml", case.resolved_toml())
        # progress through the protocol
        self.phase_index = 0
        self.steps_left = None  # None: the current phase has not begun
        self.next_checkpoint = rs.checkpoint_every or 0.0
        self.wall_s = 0.0
        # what the phases measure
        self.rotation_started_at = None
        self.record_started_at = None
        self.warmup_s = None
        self.warmup_steady = False
        self.n_rev, self.batch = 0, 0.0
        self.shape = self.velocity = self.recorder = self.spectra = None
        self._result = None

    # ------------------------------------------------------------------ state
    @property
    def simulation(self):
        return self.model.sim

    @property
    def end_time(self):
        """Simulated time (s) at which the protocol ends (its last phase with an end time)."""
        ends = [p.end_time_s for p in self.protocol if hasattr(p, "end_time_s")]
        return max(ends) if ends else self.case.run.settle + self.case.run.simulated

    @property
    def finished(self):
        return self.phase_index >= len(self.protocol)

    @property
    def phase(self):
        """The phase now running (None once finished)."""
        return None if self.finished else self.protocol[self.phase_index]

    @property
    def checkpoint_path(self):
        return None if self.output is None else self.output / "checkpoint.pkl"

    def say(self, level, text):
        self.observer.message(level, text)

    def __getstate__(self):
        state = self.__dict__.copy()
        state["observer"] = None  # observers belong to the process that watches, not to the run
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self.observer = RunObserver()

    # ------------------------------------------------------------------ running
    def advance(self, until=None):
        """Run the phases left, or stop once the simulated time reaches ``until`` (s; a checkpoint is written
        there when the run checkpoints). Returns True when the protocol has ended (results ready).

        A :class:`~millsim.dem.simulation.SimulationUnstable` stops the run: the power trace up to there is
        written to ``timeseries.nc`` in the output folder, and the error is raised again.
        """
        from millsim.dem.simulation import SimulationUnstable

        if until is not None and not (until > 0 and math.isfinite(until)):
            raise InputError(f"until = {until!r} is invalid: it must be a simulated time > 0 (s)")
        sim, rs = self.simulation, self.case.run
        can_checkpoint = rs.checkpoint_every is not None and self.output is not None
        self.observer.started(self)
        t_wall = time.perf_counter()
        while not self.finished:
            phase = self.protocol[self.phase_index]
            if self.steps_left is None:
                self.steps_left = phase.begin(self)
                self.observer.phase_started(self, phase)
            chunk = max(1, int(round(CHUNK_S / time_step(sim))))
            while self.steps_left > 0:
                n = min(chunk, self.steps_left)
                t0, s0 = time.perf_counter(), sim.step
                try:
                    sim.run(steps=n)
                except SimulationUnstable:
                    self.wall_s += time.perf_counter() - t_wall
                    self._write_partial()
                    raise
                self.steps_left -= n
                if phase.after_chunk(self):
                    self.steps_left = 0
                self.observer.progress(self, (sim.step - s0) / max(time.perf_counter() - t0, 1e-9))
                due = can_checkpoint and sim.time >= self.next_checkpoint - 1e-12
                stop = until is not None and sim.time >= until - 1e-12
                if due or (stop and can_checkpoint):
                    self.wall_s += time.perf_counter() - t_wall
                    t_wall = time.perf_counter()
                    while self.next_checkpoint <= sim.time + 1e-12:
                        self.next_checkpoint += rs.checkpoint_every
                    self.checkpoint()
                if stop:
                    self.wall_s += time.perf_counter() - t_wall
                    self.observer.finished(self)
                    return False
            phase.end(self)
            self.phase_index += 1
            self.steps_left = None
        self.wall_s += time.perf_counter() - t_wall
        self._result = self._make_result()
        if self.output is not None:
            self._result.to_folder(self.output, figures=self.case.run.figures)
            self.write_snapshot(self.output / "snapshot.h5")
            self.checkpoint_path.unlink(missing_ok=True)  # the run is complete: its results replace it
        self.observer.finished(self)
        return True

    def run(self):
        """Run to the end of the protocol; returns the :class:`~millsim.run.RunResult`."""
        self.advance()
        return self._result

    def result(self):
        """The :class:`~millsim.run.RunResult` of a finished run."""
        if self._result is None:
            raise InputError("the run has not finished: call advance() (or run()) until it returns True")
        return self._result

    # ------------------------------------------------------------------ changing the charge
    def change_charge(self, remove=None, add=None, resize=None):
        """Remove, resize and add bodies between phases (or after the run), the walls' angle and the time kept.

        ``remove``: particle ids. ``resize``: (ids, diameters in m). ``add``: a mapping with ``positions``
        ((N, 3) m), ``diameters`` (m), ``material`` (a case material), ``kind`` ("ball" or "rock", default
        "rock") and optionally ``velocities`` ((N, 3) m/s). Bodies that would reach into the liner or past
        the ends of the simulated length, or overlap other bodies, by more than 1 % of their radius are refused
        and nothing changes. A smaller body lowers the time step. Then :meth:`continue_for` runs on.
        """
        from millsim.case.build import liner_penetration

        if self.steps_left not in (None, 0) or self.recorder is not None:
            raise InputError(f"the charge can change between phases only (now in {self.phase.name!r}): call "
                             f"change_charge after advance() returns")
        sim, case = self.simulation, self.case
        if add is not None:
            unknown = set(add) - {"positions", "diameters", "material", "kind", "velocities"}
            if unknown or not {"positions", "diameters", "material"} <= set(add):
                raise InputError(f"add = {sorted(add)}: give positions, diameters and material (optionally kind and "
                                 f"velocities){f'; unknown: {sorted(unknown)}' if unknown else ''}")
            if add["material"] not in case.materials:
                raise InputError(f"add: material {add['material']!r} is not a case material; valid: "
                                 f"{sorted(case.materials)}")
            pos = np.atleast_2d(np.asarray(add["positions"], float))
            d = np.broadcast_to(np.asarray(add["diameters"], float), (pos.shape[0],))
            if pos.shape[1] != 3 or not (np.all(np.isfinite(pos)) and np.all(d > 0) and np.all(np.isfinite(d))):
                raise InputError("add: positions must be a finite (N, 3) array (m) and diameters > 0 (m)")
            self._check_clear_of_liner(liner_penetration(self.model, pos, d / 2), d / 2, "added body")
        if resize is not None:
            ids, diameters = resize
            ids = np.atleast_1d(np.asarray(ids, np.int64))
            row_of = {int(p): k for k, p in enumerate(sim.state.particle_id)}
            missing = [int(i) for i in ids if int(i) not in row_of]
            if missing:
                raise InputError(f"resize: particle id {missing[0]} does not exist")
            rows = np.array([row_of[int(i)] for i in ids], np.int64)
            d_new = np.broadcast_to(np.asarray(diameters, float), ids.shape)
            where = sim.state.position[rows]
            self._check_clear_of_liner(liner_penetration(self.model, where, d_new / 2), d_new / 2, "resized body")
        if remove is not None:
            sim.remove_particles(remove)
        if resize is not None:
            sim.resize_particles(ids, d_new / 2)
        if add is not None:
            sim.add_particles(pos, d / 2, add["material"], particle_type=body_type(add.get("kind", "rock"), "add.kind"),
                              velocities=add.get("velocities"))
        self.model.update_fillings()

    @staticmethod
    def _check_clear_of_liner(penetration, radius, what):
        worst = int(np.argmax(penetration / radius)) if penetration.size else 0
        if penetration.size and penetration[worst] > 0.01 * radius[worst]:
            raise InputError(f"{what} {worst} would reach {penetration[worst] * 1e3:.3g} mm into the liner or past "
                             f"the ends of the simulated length (at most 1 % of its radius, "
                             f"{0.01 * radius[worst] * 1e3:.3g} mm); move it inward")

    def continue_for(self, record_s, hold_s=0.0):
        """Append a hold of ``hold_s`` (the charge finds its motion again) and a record phase of ``record_s``
        (whole revolutions of it) to the protocol; :meth:`advance` then runs them and makes a new result,
        averaged over the new record phase."""
        for name, value in (("record_s", record_s), ("hold_s", hold_s)):
            if not (np.isfinite(value) and value >= 0):
                raise InputError(f"{name} = {value!r} is invalid: it must be >= 0 (s)")
        if not record_s > 0:
            raise InputError(f"record_s = {record_s!r} is invalid: it must be > 0 (s)")
        t = self.simulation.time
        self.protocol += [Hold(t + hold_s), Record(t + hold_s + record_s), Tail(t + hold_s + record_s)]
        self._result = None

    # ------------------------------------------------------------------ snapshots
    def write_snapshot(self, path):
        """The particles, the walls' angles and speeds, and the time, as HDF5 (:mod:`millsim.run.snapshot`)."""
        return write_snapshot(path, self)

    @classmethod
    def from_snapshot(cls, case, path, output=None, *, observer=None):
        """A run of ``case`` that starts from the bodies, wall angles and time of a snapshot written by
        :meth:`write_snapshot` (contacts start afresh: the first steps differ from the run that wrote it).
        A snapshot of a turning mill goes on at speed (no settling, no spin-up); one at rest starts the
        default protocol. The snapshot must be of the same mill and liner."""
        from millsim.case import build_mill

        data = read_snapshot(path, case)
        model = build_mill(case, place_charge=False)
        sim = model.sim
        for (material, kind) in dict.fromkeys(zip(data["material"], data["kind"])):
            sel = (data["material"] == material) & (data["kind"] == kind)
            sim.add_particles(data["position"][sel], data["radius"][sel], material, particle_type=body_type(kind),
                              velocities=data["velocity"][sel], angular_velocities=data["angular_velocity"][sel],
                              columns={k: v[sel] for k, v in data["columns"].items()},
                              overlap_tolerance=sim.max_overlap_fraction)
        for w, (angle, speed) in enumerate(zip(data["wall_angle"], data["wall_angular_speed"])):
            sim.set_wall_angle(w, angle)
            sim.set_wall_angular_speed(w, speed)
        sim.time = float(data["time"])
        model.update_fillings()
        if model.breakage is not None:
            model.breakage.adopt_restored_rocks()
        rotating = bool(np.any(data["wall_angular_speed"] != 0))
        run = cls(case, output, model=model, observer=observer, case_file=f"(snapshot {path})",
                  protocol=default_protocol(case, start_time=sim.time, rotating=rotating))
        return run

    # ------------------------------------------------------------------ checkpoints
    def checkpoint(self, path=None):
        """Pickle the whole run to ``path`` (default: output/checkpoint.pkl), atomically."""
        import millsim
        from millsim.io.checkpoint import write_checkpoint

        path = Path(path) if path is not None else self.checkpoint_path
        if path is None:
            raise InputError("checkpoint: this run has no output folder; give a path")
        write_checkpoint(path, self, millsim.__version__)
        return path

    @classmethod
    def resume(cls, source, observer=None):
        """The run checkpointed in ``source`` (a results folder or a checkpoint file); it writes to that folder."""
        import millsim
        from millsim.io.checkpoint import read_checkpoint

        source = Path(source)
        path = source / "checkpoint.pkl" if source.is_dir() or source.suffix != ".pkl" else source
        run = read_checkpoint(path, millsim.__version__)
        if not isinstance(run, cls):
            raise InputError(f"{str(path)!r} is a checkpoint of an older run format; run the case again")
        run.output = path.parent
        run.observer = observer or RunObserver()
        return run

    # ------------------------------------------------------------------ results
    def _attrs(self, **extra):
        import millsim

        return dict(case=self.case.name, case_hash=self.case_hash, seed=self.case.run.seed,
                    millsim_version=millsim.__version__, **extra)

    def _write_partial(self):
        """What an unstable run computed before it stopped: the power trace and centre of mass."""
        if self.output is None:
            return
        from millsim.spectra import write_spectra_netcdf

        write_spectra_netcdf(self.power.to_dataset(self._attrs(stopped_at_s=self.simulation.time)),
                             self.output / "timeseries.nc")

    def _make_result(self):
        from millsim.mill.charge_motion import steady_state_time
        from millsim.models.cross_checks import empirical_power_checks
        from millsim.spectra import spectra_summary

        import millsim

        case, model, power, shape, spectra = self.case, self.model, self.power, self.shape, self.spectra
        sim, rs, period = model.sim, case.run, self.period
        since = self.record_started_at
        mean_w, se_w = power.mean_and_stderr(since=since, period=period)
        try:
            toe, shoulder = shape.angles()
        except InputError as err:
            self.say("note", f"no toe or shoulder: {err}")
            toe = shoulder = float("nan")
        # steady state: the centre of mass stays within 1 % of D, window means over half revolutions
        com = np.asarray(power.com)
        steady = [steady_state_time(power.time, com[:, a], window=period / 2, band=0.01 * case.mill.diameter).time_s
                  for a in (0, 1)] if len(com) > 4 else [None]
        steady_at = None if None in steady else max(steady)
        if steady_at is None or steady_at > since:
            self.say("note", f"the charge's centre of mass "
                             f"{'never settled' if steady_at is None else f'settled only at t = {steady_at:.2f} s'}"
                             f" (averaging began at {since:.2f} s): lengthen run.warmup or run.simulated")
        headline = spectra_summary(spectra)
        scale = model.length_scale
        st = sim.state
        net_kw = mean_w * scale / 1000.0
        cx, cy = shape.com / max(shape.n_snapshots, 1)
        checks = empirical_power_checks(
            case, model.ball_filling, model.ore_filling, charge_mass_kg=float(st.mass.sum()) * scale,
            ball_mass_kg=float(st.mass[st.particle_type == BALL].sum()) * scale,
            com_angle_deg=math.degrees(math.atan2(cx, -cy)), dem_kw=net_kw)
        drive_kw = None
        if case.drive.losses:
            from millsim.models import drive_input_power

            drive_kw = drive_input_power(net_kw, case.drive.losses)
        summary = RunSummary(
            case=case.name, case_file=self.case_file,
            case_parameters={"diameter": case.mill.diameter, "length": case.mill.length,
                             "simulated_length": model.length},
            case_hash=self.case_hash, millsim_version=millsim.__version__, seed=rs.seed, n_particles=len(st),
            ball_filling=model.ball_filling, ore_filling=model.ore_filling, time_step_s=sim.time_step,
            simulated_s=rs.simulated, warmup_s=self.warmup_s, warmup="auto" if rs.warmup == "auto" else "fixed",
            warmup_reached_steady=None if rs.warmup != "auto" else self.warmup_steady, wall_s=self.wall_s,
            numba_threads=sim.n_threads,
            speed_fraction_critical=case.speed_fraction_critical(), steady_state_at_s=steady_at,
            toe_angle_deg=math.degrees(toe) if math.isfinite(toe) else None,
            shoulder_angle_deg=math.degrees(shoulder) if math.isfinite(shoulder) else None,
            net_power_w=mean_w, net_power_w_stderr=se_w, net_power_w_per_m=mean_w / model.length,
            net_power_kw=net_kw, net_power_kw_stderr=se_w * scale / 1000.0,
            power_averaged_over_revolutions=int(math.floor((power.time[-1] - since) / period + 1e-9)),
            collisions=len(sim.events), dissipated_energy_j=sim.events.dissipated_energy,
            spectra_revolutions=int(spectra.attrs["n_batches"]), energy_balance=headline["energy_balance"],
            collision_frequency_per_s={k: v["collision_frequency_per_s"]
                                       for k, v in headline["contact_classes"].items()},
            E80_total_j={k: v["E80_total_j"] for k, v in headline["contact_classes"].items()},
            model_cross_checks=checks, drive_input_power_kw=drive_kw)
        snapshot = ChargeSnapshot(sim.time, st.position.copy(), st.velocity.copy(), st.radius.copy(), st.particle_type.copy(),
                                  sim.wall_angle(model.drum_walls[0]))
        breakage = model.breakage
        return RunResult(case=case, summary=summary, power=power.to_dataset(self._attrs()), spectra=spectra,
                         velocity_field=self.velocity.to_dataset(self._attrs()), snapshot=snapshot,
                         averaging_started_s=since, toe_shoulder_rad=(toe, shoulder),
                         breakage_summary=None if breakage is None else {**breakage.summary(), **self._attrs()},
                         breakage=None if breakage is None else breakage.to_dataset(self._attrs()))


def run_case(case, output=None, observer=None):
    """Run ``case`` (a :class:`~millsim.case.Case`, or a path to its TOML file) through its protocol; returns
    the :class:`~millsim.run.RunResult` and, with ``output``, writes the results folder there."""
    from millsim.case import load_case

    case_file = None
    if not hasattr(case, "run"):
        case_file = str(case)
        case = load_case(Path(case) if not isinstance(case, Path) else case)
    return MillRun(case, output, observer=observer, case_file=case_file).run()
