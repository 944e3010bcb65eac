"""The case file: a TOML description of a mill run, validated by pydantic, SI inside.

Dimensional values are written with their units ("300 mm", "7800 kg/m3", "100 MPa", "4 s"); speed
as a share of critical ("75 %Nc") or in rpm. Every model keeps SI floats after validation, and
:meth:`Case.resolved_toml` writes the case back with every default filled in and the units
stated, so that the results folder holds a case file that reproduces the run.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, ValidationInfo, model_validator

from millsim._toml import read_toml, validation_message
from millsim._validation import InputError
from millsim.dem.registry import NORMAL_LAWS, ROLLING_LAWS
from millsim.case.quantities import format_quantity, parse_quantity, parse_speed



def _quantity(unit):
    def convert(value, info: ValidationInfo):
        if isinstance(value, float) and info.context and info.context.get("si"):
            return value  # already SI (a model built in Python)
        return parse_quantity(info.field_name, value, unit)

    return Annotated[float, BeforeValidator(convert), Field(json_schema_extra={"unit": unit})]


def _time_or_auto():
    def convert(value, info: ValidationInfo):
        if value == "auto" or (isinstance(value, float) and info.context and info.context.get("si")):
            return value
        return parse_quantity(info.field_name, value, "s")

    return Annotated[float | Literal["auto"], BeforeValidator(convert), Field(json_schema_extra={"unit": "s"})]


Length = _quantity("m")
Time = _quantity("s")
Mass = _quantity("kg")
Density = _quantity("kg/m3")
Pressure = _quantity("Pa")
Velocity = _quantity("m/s")
MassRate = _quantity("kg/s")
Rate = _quantity("1/s")
Area = _quantity("m2")
VolumeRate = _quantity("m3/s")
MassPerEnergy = _quantity("kg/J")
AreaPerEnergy = _quantity("m2/J")
Energy = _quantity("J")
SpecificEnergy = _quantity("J/kg")
Angle = _quantity("deg")
AngularRate = _quantity("deg/s")
TimeOrAuto = _time_or_auto()


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_default=True)

    def _require(self, section, positive=(), nonnegative=()):
        """ValueError naming the first field of ``section`` that is not > 0 (or >= 0); None is allowed."""
        for names, ok, rule in ((positive, lambda v: v > 0, "> 0"), (nonnegative, lambda v: v >= 0, ">= 0")):
            for name in names:
                value = getattr(self, name)
                values = value if isinstance(value, list) else [value]
                if value is not None and not all(math.isfinite(v) and ok(v) for v in values):
                    raise ValueError(f"{section}.{name} = {value!r} is invalid: it must be {rule}")


class Mill(_Section):
    """The drum: inside-liner diameter and length, and the part of it that is simulated."""

    @model_validator(mode="after")
    def _check(self):
        self._require("mill", positive=("diameter", "length", "slice_length", "cone_length"),
                      nonnegative=("trunnion_diameter",))
        if (self.cone_length is None) != (self.trunnion_diameter is None):
            raise ValueError("mill: cone ends need both cone_length and trunnion_diameter (or neither: flat ends)")
        if self.trunnion_diameter is not None and not self.trunnion_diameter < self.diameter:
            raise ValueError(f"mill.trunnion_diameter = {self.trunnion_diameter:g} m is invalid: it must be smaller "
                             f"than mill.diameter = {self.diameter:g} m")
        return self

    @property
    def has_cones(self):
        return self.cone_length is not None

    diameter: Length = Field(description="inside-liner diameter")
    length: Length = Field(description="effective grinding length of the real mill (power is scaled to it)")
    slice_length: Length | None = Field(None, description="length simulated as a periodic slice; none: the "
                                                          "whole length between end walls",
                                        json_schema_extra={"unit": "m"})
    cone_length: Length | None = Field(None, description="axial length of each conical end (feed and discharge); "
                                                         "none: flat ends", json_schema_extra={"unit": "m"})
    trunnion_diameter: Length | None = Field(None, description="diameter where the cones meet the trunnions",
                                             json_schema_extra={"unit": "m"})


class Liner(_Section):
    """Lifter bars on the shell (rectangular or trapezoidal, on curved or flat plates), a wave liner, or an STL file."""

    type: Literal["lifters", "wave", "stl"] = "lifters"
    count: int = Field(8, ge=0, description="number of lifter bars (type = wave: of waves)")
    height: Length = Field("10 mm", description="radial height of a lifter above the shell (wave: crest above "
                                                "trough)")
    top_width: Length = Field("10 mm", description="tangential width of a lifter's top")
    base_width: Length | None = Field(None, description="tangential width at the shell; none: = top_width "
                                                        "(rectangular bars); wider: trapezoidal",
                                      json_schema_extra={"unit": "m"})
    face_angle: float | None = Field(None, description="angle of a lifter's faces from the radial direction, deg "
                                                       "(instead of base_width: base = top + 2 h tan(angle))")
    plates: Literal["curved", "flat"] = Field("curved", description="shell plates between lifters: following the "
                                                                    "shell, or flat chords")
    stl: Path | None = Field(None, description="STL liner (type = stl), closed or open, normals facing the charge")
    stl_units: Literal["m", "mm"] = "mm"
    material: str = "liner"

    @model_validator(mode="after")
    def _check(self):
        self._require("liner", positive=("top_width", "base_width"), nonnegative=("height",))
        if self.type == "stl" and self.stl is None:
            raise ValueError("liner.type = 'stl' needs liner.stl = \"path/to/liner.stl\"")
        if self.face_angle is not None:
            if self.base_width is not None:
                raise ValueError("liner: give base_width or face_angle, not both")
            if not 0.0 <= self.face_angle < 60.0:
                raise ValueError(f"liner.face_angle = {self.face_angle!r} deg is invalid: it must lie in [0, 60)")
            self.base_width = self.top_width + 2.0 * self.height * math.tan(math.radians(self.face_angle))
            self.face_angle = None  # resolved into base_width (the resolved case states the width)
        if self.base_width is not None and self.base_width < self.top_width:
            raise ValueError(f"liner.base_width = {self.base_width:g} m is invalid: it must be >= top_width "
                             f"({self.top_width:g} m)")
        return self


class Operation(_Section):
    """Speed (as a share of critical or rpm) and rotation: axis z through the origin, explicit direction."""

    speed: str = Field("75 %Nc", description="\"75 %Nc\" (share of critical) or \"18.5 rpm\"")
    critical_speed_diameter: Literal["inside-liner", "minus-ball"] = Field(
        "inside-liner", description="critical speed from the inside-liner diameter D (the standard) or D - d_ball")
    direction: Literal["counterclockwise", "clockwise"] = Field(
        "counterclockwise", description="seen from +z (the axis of rotation is z, through the origin)")

    @model_validator(mode="after")
    def _check(self):
        parse_speed("operation.speed", self.speed)
        return self


class Charge(_Section):
    """Balls (filling and sizes) and ore (filling and sizes) as beds of a given porosity."""

    ball_filling: float = Field(0.30, description="J_b: share of the mill volume taken by the ball bed")
    ball_sizes: list[Length] = Field(["10 mm"], description="ball diameters", json_schema_extra={"unit": "m"})
    ball_mass_fractions: list[float] | None = Field(None, description="mass fraction of each ball size; none: "
                                                                      "equal")
    ball_charge: Literal["sizes", "seasoned"] = Field(
        "sizes", description="sizes: ball_sizes with ball_mass_fractions; seasoned: the equilibrium charge of "
                             "make-up balls of makeup_ball_size worn down to discard_ball_size")
    makeup_ball_size: Length | None = Field(None, description="seasoned charge: diameter of the balls added",
                                            json_schema_extra={"unit": "m"})
    discard_ball_size: Length | None = Field(None, description="seasoned charge: balls leave (through the grate or "
                                                               "as scats) below this diameter",
                                             json_schema_extra={"unit": "m"})
    seasoned_classes: int = Field(4, ge=1, le=20, description="seasoned charge: number of ball sizes simulated")
    ball_material: str = "steel"
    ore_filling: float = Field(0.0, description="share of the mill volume taken by the ore bed (J_t - J_b)")
    ore_size_range: list[Length] | None = Field(None, description="[smallest, largest] rock diameter",
                                                json_schema_extra={"unit": "m"})
    ore_distribution: Literal["equal-mass-per-log-size"] = "equal-mass-per-log-size"
    ore_material: str = "ore"
    porosity: float = Field(0.40, description="bed porosity of both beds")
    placement: Literal["auto", "random", "lattice"] = Field(
        "auto", description="where the bodies start: random (low in the drum, a loose bed that settles), lattice "
                            "(square lattices from the bottom up, largest lowest: any filling fits) or auto "
                            "(random where the bed fits loosely, lattice otherwise)")

    @model_validator(mode="after")
    def _check(self):
        for name in ("ball_filling", "ore_filling"):
            value = getattr(self, name)
            if not 0.0 <= value <= 0.5:
                raise ValueError(f"charge.{name} = {value!r} is invalid: it must lie in [0, 0.5]")
        total = self.ball_filling + self.ore_filling
        if not 0.0 < total <= 0.5:
            raise ValueError(f"charge total filling J_t = {total:g} is invalid: it must lie in (0, 0.5]")
        if not 0.0 < self.porosity < 1.0:
            raise ValueError(f"charge.porosity = {self.porosity!r} is invalid: it must lie in (0, 1)")
        if self.ball_charge == "seasoned":
            self._season()
        if self.ball_filling > 0:
            if not self.ball_sizes or min(self.ball_sizes) <= 0:
                raise ValueError("charge.ball_sizes must list positive diameters")
            if self.ball_mass_fractions is not None:
                f = self.ball_mass_fractions
                if len(f) != len(self.ball_sizes) or min(f) < 0 or not math.isclose(sum(f), 1.0, abs_tol=1e-6):
                    raise ValueError(f"charge.ball_mass_fractions = {f!r} is invalid: one fraction >= 0 per ball "
                                     f"size ({len(self.ball_sizes)}), summing to 1")
        if self.ore_filling > 0:
            r = self.ore_size_range
            if r is None or len(r) != 2 or not 0 < r[0] <= r[1]:
                raise ValueError(f"charge.ore_size_range = {r!r} is invalid: give [smallest, largest] rock "
                                 f"diameters, 0 < smallest <= largest")
        return self

    def _season(self):
        from millsim.mill.charge import seasoned_ball_charge

        self._require("charge", positive=("makeup_ball_size", "discard_ball_size"))
        top, bottom = self.makeup_ball_size, self.discard_ball_size
        if top is None or bottom is None or not bottom < top:
            raise ValueError(f"charge.ball_charge = 'seasoned' needs makeup_ball_size > discard_ball_size > 0 (got "
                             f"{top!r} and {bottom!r} m)")
        sizes, fractions = seasoned_ball_charge(top, bottom, self.seasoned_classes)
        given = {"ball_sizes", "ball_mass_fractions"} & self.model_fields_set
        if given and not (len(self.ball_sizes) == len(sizes) and all(
                math.isclose(a, b, rel_tol=1e-6) for a, b in zip(self.ball_sizes, sizes))):
            raise ValueError("charge: a seasoned charge sets ball_sizes and ball_mass_fractions itself; "
                             "remove them or use ball_charge = 'sizes'")
        self.ball_sizes, self.ball_mass_fractions = [float(d) for d in sizes], [float(f) for f in fractions]

    @property
    def fractions(self):
        n = len(self.ball_sizes)
        return self.ball_mass_fractions or [1.0 / n] * n


class Material(_Section):
    density: Density
    youngs_modulus: Pressure
    poisson_ratio: float = Field(0.3, gt=-1.0, lt=0.5)
    real_youngs_modulus: Pressure | None = Field(
        None, description="the material's own Young's modulus where youngs_modulus is softened for the DEM: it shares "
                          "each collision's energy between the bodies (the split by stiffness of the spectra and of "
                          "breakage in the DEM); none: youngs_modulus", json_schema_extra={"unit": "Pa"})

    @model_validator(mode="after")
    def _check(self):
        self._require("materials", positive=("density", "youngs_modulus", "real_youngs_modulus"))
        return self

    @property
    def split_modulus(self):
        """(Young's modulus Pa, Poisson ratio) that share a collision's energy: the real modulus where given."""
        return (self.real_youngs_modulus or self.youngs_modulus, self.poisson_ratio)


class ContactPair(_Section):
    """Restitution, static and rolling friction of one pair of materials (either order)."""

    pair: tuple[str, str]
    restitution: float = Field(gt=0.0, le=1.0)
    friction: float = Field(ge=0.0)
    rolling_friction: float = Field(0.0, ge=0.0)


def _engine_default(name):
    """The engine's default of a ContactModel option: the case file's default is the same."""
    from dataclasses import fields

    from millsim.dem.materials import ContactModel

    return next(f.default for f in fields(ContactModel) if f.name == name)


class ContactModelSpec(_Section):
    """The contact laws (millsim.dem.ContactModel): the choices and the defaults are the engine's."""

    normal: Literal[tuple(NORMAL_LAWS)] = _engine_default("normal")
    rolling: Literal[tuple(ROLLING_LAWS)] = _engine_default("rolling")
    damping: Literal["exact", "liggghts"] = Field(_engine_default("damping"), description=(
        "exact: the damping ratio that gives each pair's restitution for this law; liggghts: the closed form of "
        "EDEM and LIGGGHTS (Hertz rebounds about 5 % faster at e = 0.6)"))
    characteristic_velocity: Velocity = Field("1 m/s", description="linear and hysteretic laws: the impact speed "
                                                                  "at which the stiffness taken from the moduli "
                                                                  "gives Hertz's overlap (LIGGGHTS' "
                                                                  "characteristicVelocity); the impact speeds "
                                                                  "of the mill, a few m/s in a large one")
    tangential_stiffness_ratio: float = Field(_engine_default("tangential_stiffness_ratio"), gt=0.0, le=10.0,
                                              description="k_t / k_n of the linear and hysteretic laws")
    rolling_damping: float = Field(_engine_default("rolling_damping"), ge=0.0, le=10.0,
                                   description="viscous damping ratio of the EPSD rolling law")
    limit_force: bool = Field(_engine_default("limit_force"), description="no attractive normal force at the end "
                                                                          "of a damped contact")
    wall_rolling: Literal["relative", "absolute"] = Field(_engine_default("wall_rolling"), description=(
        "rolling resistance at walls on the spin relative to the wall, or on the particle's own spin (LIGGGHTS)"))
    tangential_cap: Literal["coulomb", "liggghts"] = Field(_engine_default("tangential_cap"), description=(
        "coulomb: spring plus dashpot capped at mu F_n; liggghts: the spring alone capped"))

    @model_validator(mode="after")
    def _check(self):
        v = self.characteristic_velocity
        if not (math.isfinite(v) and 0 < v <= 100.0):
            raise ValueError(f"contact_model.characteristic_velocity = {v:g} m/s is invalid: it must lie in (0, 100] "
                             f"m/s (impact speeds in mills are a few m/s, about 15 in the largest)")
        return self


class Run(_Section):
    simulated: Time = Field("4.6 s", description="simulated time after the charge has settled")
    warmup: TimeOrAuto = Field("1.5 s", description="time from the start of rotation before anything is collected; "
                                                     "\"auto\": until the centre of mass and the power are steady "
                                                     "(at most warmup_max)")
    warmup_max: Time = Field("6 s", description="longest automatic warm-up")
    settle: Time = Field("0.2 s", description="settling at rest before the mill starts")
    spin_up: TimeOrAuto = Field("auto", description="the drum's speed ramps up linearly from rest over this long, "
                                                    "part of the warm-up; 0 s: full speed at once; \"auto\": a "
                                                    "quarter of a revolution, at most the warm-up")
    power_every: Time = Field("0.02 s", description="interval of the power trace")
    vtk_every: Time | None = Field("0.1 s", description="ParaView frames every this long; 0 s: no frames",
                                   json_schema_extra={"unit": "s"})
    record_events: bool = False
    figures: bool = Field(True, description="write the PNG figures into the results folder (a sweep of many "
                                            "points may leave them out)")
    checkpoint_every: Time | None = Field("1 s", description="simulated time between checkpoints; none: no "
                                                             "checkpoints (runs that record events write none)",
                                          json_schema_extra={"unit": "s"})
    time_step_fraction: float = Field(0.2, gt=0.0, le=1.0, description="of the Rayleigh time (Hertz)")
    seed: int = Field(12345, ge=0)

    @property
    def longest_warmup(self):
        """The warm-up (s), or for an automatic one its cap warmup_max."""
        return self.warmup_max if self.warmup == "auto" else self.warmup

    @model_validator(mode="after")
    def _check(self):
        self._require("run", positive=("simulated", "power_every", "checkpoint_every", "warmup_max"),
                      nonnegative=("settle", "vtk_every"))
        if self.spin_up != "auto":
            self._require("run", nonnegative=("spin_up",))
            if self.spin_up > self.longest_warmup:
                raise ValueError(f"run.spin_up = {self.spin_up:g} s must not exceed run."
                                 f"{'warmup_max' if self.warmup == 'auto' else 'warmup'} = {self.longest_warmup:g} s: "
                                 f"nothing is collected before the drum is at speed")
        if self.warmup == "auto":
            if not self.simulated > self.warmup_max:
                raise ValueError(f"run.simulated = {self.simulated:g} s must exceed run.warmup_max = "
                                 f"{self.warmup_max:g} s (the longest automatic warm-up)")
        else:
            self._require("run", nonnegative=("warmup",))
            if not self.simulated > self.warmup:
                raise ValueError(f"run.simulated = {self.simulated:g} s must exceed run.warmup = {self.warmup:g} s")
        # the mean power and its standard error take five batches of samples after the warm-up
        record = self.simulated - self.longest_warmup
        if record < 5 * self.power_every * (1 - 1e-9):
            raise ValueError(f"run.simulated = {self.simulated:g} s leaves {record:g} s after the "
                             f"{'longest ' if self.warmup == 'auto' else ''}warm-up ({self.longest_warmup:g} s): at "
                             f"least 5 x run.power_every = {5 * self.power_every:g} s is needed for the mean power")
        return self


class Drive(_Section):
    """Losses between the shell and the drive's input, each a fraction (Lvov & Chitalov 2021: motor 0.085, bearings and
    gears 0.025, gearbox 0.02); none: only the net power is reported."""

    losses: dict[str, float] = Field(default_factory=dict, description="name = fractional loss in [0, 1)")

    @model_validator(mode="after")
    def _check(self):
        for name, loss in self.losses.items():
            if not (math.isfinite(loss) and 0.0 <= loss < 1.0):
                raise ValueError(f"drive.losses.{name} = {loss!r} is invalid: it must lie in [0, 1)")
        return self


class PbmComponent(_Section):
    """One component (ore type) of the population balance."""

    name: str = "ore"
    ore: str = Field("seed002-sag-ore", description="library ore name (millsim ores) or path of an ore TOML file "
                     "with a [tavares] table")
    density: Density = Field("2700 kg/m3", description="solid density")
    share: float = Field(1.0, ge=0.0, le=1.0, description="share of this component in the feed and initial charge")


class Pbm(_Section):
    """The microscale population balance run on the DEM's spectra (millsim.pbm)."""

    mode: Literal["batch", "continuous"] = Field("batch", description="batch grinding of an initial charge, or a "
                                                 "continuous mill with [feed] and [grate]")
    components: list[PbmComponent] = Field(default_factory=lambda: [PbmComponent()])
    top_size: Length = Field("4 mm", description="upper edge of the coarsest size class (sqrt(2) series below it)")
    bottom_size: Length = Field("0.038 mm", description="the series stops at the first edge at or below it; a "
                                "sink class holds everything finer")
    energy_classes: int = Field(20, ge=2, le=60, description="fracture-energy classes per size class")
    duration: Time = Field("10 min", description="grinding time simulated by the population balance")
    outputs: int = Field(21, ge=2, le=2000, description="number of output times from 0 to duration")
    initial_sizes: list[Length] | None = Field(None, description="batch: [largest, smallest] size of the initial "
                                               "charge, equal mass per size class; none: the top class only",
                                               json_schema_extra={"unit": "m"})
    powder_filling: float = Field(1.0, gt=0.0, le=3.0, description="batch charge: share of the ball bed's voids "
                                  "(at the case's porosity) filled by the ore bed, itself of the same porosity "
                                  "(Rodriguez et al. 2018)")
    capture_porosity: float = Field(0.4, ge=0.0, lt=1.0, description="porosity of the bed captured in a collision")
    capture_layers: float = Field(1.0, gt=0.0, le=10.0, description="layers of particles captured (monolayer: 1)")
    bed_energy_share: float = Field(1.0, gt=0.0, le=1.0, description="share of a collision's dissipated energy "
                                    "that the captured bed takes (collisions without rocks)")
    rock_bed_energy_share: float = Field(0.5, ge=0.0, lt=1.0, description="in a collision of DEM-size rocks, the "
                                         "share of its energy that the bed beside them takes; the rocks take the "
                                         "rest (assumed; calibrate)")
    unsuccessful_share: float | None = Field(None, ge=0.0, lt=1.0, description="share of ball-ball collisions "
                                             "that catch nothing; none: measured by the spectra, else 0")
    energy_measure: Literal["normal", "total"] = Field("normal", description="which dissipated energy stresses "
                                                      "the particles: the normal part (Tavares) or all of it")
    abrasion_rate: MassPerEnergy = Field("0 kg/J", description="mass worn off DEM-size rocks per joule of shear "
                                         "energy they take")
    superficial_breakage_rate: AreaPerEnergy = Field(
        "0 m2/kWh", description="abrasion by Yahyaei et al. (2015)'s superficial breakage rate R, the share of a "
                                "rock's mass worn off per kWh of energy it takes per m2 of its surface, e.g. "
                                "\"8 m2/kWh\" (= 8 1/(kWh/m2); their pilot mills: 2 to 16): coarse rocks wear "
                                "faster per joule (k_a = R rho d / 6); with abrasion_rate, the two add up")
    minimum_energy_ratio: float = Field(0.0, ge=0.0, lt=1.0, description="stressings below this share of a "
                                        "particle's fracture energy neither damage nor break it (0: all count)")

    @model_validator(mode="after")
    def _check(self):
        if not 0 < self.bottom_size < self.top_size:
            raise ValueError(f"pbm.bottom_size = {self.bottom_size:g} m is invalid: it must lie in (0, top_size = "
                             f"{self.top_size:g} m)")
        if self.initial_sizes is not None:
            sizes = list(self.initial_sizes)
            if len(sizes) != 2 or not (0 < sizes[1] <= sizes[0] <= self.top_size):
                raise ValueError(f"pbm.initial_sizes = {self.initial_sizes!r} is invalid: give [largest, smallest] "
                                 f"with 0 < smallest <= largest <= top_size ({self.top_size:g} m)")
        shares = [c.share for c in self.components]
        if not self.components or abs(sum(shares) - 1.0) > 1e-6:
            raise ValueError(f"pbm.components: the shares {shares!r} must sum to 1")
        names = [c.name for c in self.components]
        if len(set(names)) != len(names):
            raise ValueError(f"pbm.components: names {names!r} must be distinct")
        self._require("pbm", nonnegative=("abrasion_rate", "superficial_breakage_rate"), positive=("duration",))
        return self


class Feed(_Section):
    """Fresh feed of a continuous mill: solids rate and size distribution (cumulative % passing)."""

    rate: MassRate = Field(description="solids feed rate, e.g. \"1.5 t/h\"")
    sizes: list[Length] = Field(description="sieve sizes, coarse to fine", json_schema_extra={"unit": "m"})
    passing: list[float] = Field(description="cumulative % passing each sieve size, the first 100")
    water: VolumeRate | None = Field(None, description="water fed with the solids, e.g. \"0.8 m3/h\" (sets the "
                                     "grate's discharge rate with grate.open_area)",
                                     json_schema_extra={"unit": "m3/s"})

    @model_validator(mode="after")
    def _check(self):
        self._require("feed", positive=("rate", "sizes"), nonnegative=("water",))
        if len(self.sizes) != len(self.passing) or len(self.sizes) < 2:
            raise ValueError(f"feed: sizes ({len(self.sizes)}) and passing ({len(self.passing)}) must have the same "
                             "length, at least 2")
        if any(b >= a for a, b in zip(self.sizes, self.sizes[1:])):
            raise ValueError(f"feed.sizes = {self.sizes!r} is invalid: the sizes must be strictly decreasing")
        if abs(self.passing[0] - 100.0) > 1e-9 or any(b > a for a, b in zip(self.passing, self.passing[1:])) \
                or self.passing[-1] < 0:
            raise ValueError(f"feed.passing = {self.passing!r} is invalid: the distribution must start at 100 % and "
                             "not increase (it sums to 100 %)")
        return self


class Grate(_Section):
    """Discharge grate of a continuous mill (millsim.pbm.GrateDischarge)."""

    aperture: Length = Field(description="grate aperture x_g")
    fine_size: Length = Field(description="x_m: finer solids leave like water")
    max_discharge_rate: Rate | None = Field(None, description="d_max, discharge rate of water and fines, e.g. "
                                            "\"0.01 1/s\"; none: from the slurry flow (open_area, "
                                            "radial_position and feed.water)",
                                            json_schema_extra={"unit": "1/s"})
    open_area: Area | None = Field(None, description="total open area of the grate, e.g. \"0.02 m2\" (Morrell & "
                                   "Stephenson's slurry discharge)",
                                   json_schema_extra={"unit": "m2"})
    radial_position: float | None = Field(None, gt=0.0, le=1.0, description="mean relative radial position of "
                                          "the open area (0 centre, 1 shell)")
    pebble_port_size: Length | None = Field(None, description="pebble port size x_p", json_schema_extra={"unit": "m"})
    pebble_port_share: float = Field(0.0, ge=0.0, lt=1.0, description="pebble ports' share of the open area")

    @model_validator(mode="after")
    def _check(self):
        self._require("grate", positive=("aperture", "fine_size", "pebble_port_size", "open_area"),
                      nonnegative=("max_discharge_rate",))
        slurry = (self.open_area is not None, self.radial_position is not None)
        if self.max_discharge_rate is None and not all(slurry):
            raise ValueError("grate: give max_discharge_rate, or open_area and radial_position (with feed.water) for "
                             "the discharge rate from the slurry flow")
        if self.max_discharge_rate is not None and any(slurry):
            raise ValueError("grate: max_discharge_rate and open_area / radial_position both set the discharge rate: "
                             "give one or the other")
        if not self.fine_size < self.aperture:
            raise ValueError(f"grate.fine_size = {self.fine_size:g} m is invalid: it must be below the aperture "
                             f"({self.aperture:g} m)")
        if self.pebble_port_share > 0 and (self.pebble_port_size is None or self.pebble_port_size <= self.aperture):
            raise ValueError("grate.pebble_port_size must be given and exceed the aperture when pebble_port_share > 0")
        return self


class Breakage(_Section):
    """Breakage inside the DEM (millsim.breakage.in_dem): rocks carry a fracture energy, are damaged, break into
    fragments and wear."""

    ores: dict[str, str] = Field(description="breakable material -> its ore (library name, see millsim ores, or the "
                                 "path of an ore TOML file with a [tavares] table), e.g. ore = \"seed002-sag-ore\"")
    min_fragment_size: Length | None = Field(None, description="fragments and worn rocks below this size leave the "
                                             "DEM for the fines account; none: the smallest rock of the charge",
                                             json_schema_extra={"unit": "m"})
    damage_model: Literal["tavares", "incremental"] = Field(
        "tavares", description="tavares: damage by the Tavares & King equation, breakage at the fracture energy; "
                               "incremental: damage (E - E0)/E_b above the elastic threshold, breakage at 1")
    elastic_threshold: SpecificEnergy = Field("0 J/kg", description="incremental damage: E0, below which a "
                                              "collision leaves no damage")
    energy_measure: Literal["loading", "normal", "dissipated"] = Field(
        "loading", description="the energy of a collision that stresses the bodies: the work of its loading phase, "
                               "its normal dissipation, or all its dissipation")
    split: Literal["stiffness", "mass"] = Field("stiffness", description="how a collision's energy is shared "
                                                "between its bodies")
    moduli: dict[str, Pressure] = Field(default_factory=dict, description="material -> real Young's modulus for "
                                        "the split by stiffness, where the DEM's is softened; default: the "
                                        "material's real_youngs_modulus",
                                        json_schema_extra={"unit": "Pa"})
    minimum_energy: Energy = Field("1e-4 J", description="collision energies a body takes below this do nothing")
    absorption_efficiency: float = Field(1.0, gt=0.0, le=1.0, description="share of its energy a body absorbs")
    abrasion_rate: MassPerEnergy = Field("0 kg/J", description="mass worn off a rock per joule of shear energy it "
                                         "takes")
    qualified_size: Length = Field("25 mm", description="the summary's qualified mass lies below this size")
    interval: Time = Field("0.01 s", description="simulated time between replacement and abrasion steps")

    @model_validator(mode="after")
    def _check(self):
        if not self.ores:
            raise ValueError("breakage.ores is empty: name the ore of each breakable material, e.g. ore = "
                             "\"seed002-sag-ore\"")
        self._require("breakage", positive=("min_fragment_size", "qualified_size", "interval"),
                      nonnegative=("elastic_threshold", "minimum_energy", "abrasion_rate"))
        if self.interval > 1.0:
            raise ValueError(f"breakage.interval = {self.interval:g} s is invalid: it must lie in (0, 1] s (a broken "
                             f"rock waits up to that long for its fragments)")
        for name, value in self.moduli.items():
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"breakage.moduli.{name} = {value!r} is invalid: it must be > 0 (Pa)")
        return self


class Case(_Section):
    """A mill run: the mill, its liner, how it turns, its charge, the materials and the run."""

    name: str = "unnamed case"
    description: str = ""
    mill: Mill
    liner: Liner = Liner()
    operation: Operation = Operation()
    charge: Charge = Charge()
    materials: dict[str, Material]
    contacts: list[ContactPair]
    contact_model: ContactModelSpec = ContactModelSpec()
    run: Run = Run()
    drive: Drive = Drive()
    pbm: Pbm | None = None
    feed: Feed | None = None
    grate: Grate | None = None
    breakage: Breakage | None = None

    @model_validator(mode="after")
    def _check(self):
        if self.pbm is not None and self.pbm.mode == "continuous" and (self.feed is None or self.grate is None):
            raise ValueError("pbm.mode = 'continuous' needs a [feed] and a [grate] section")
        if self.grate is not None and self.grate.max_discharge_rate is None and \
                (self.feed is None or not self.feed.water):
            raise ValueError("grate.open_area sets the discharge rate from the slurry flow: give feed.water (> 0), "
                             "e.g. \"0.8 m3/h\"")
        if self.pbm is not None and self.grate is not None and self.grate.aperture >= self.pbm.top_size:
            raise ValueError(f"grate.aperture = {self.grate.aperture:g} m is invalid: it must lie below pbm.top_size "
                             f"({self.pbm.top_size:g} m)")
        if self.pbm is not None and self.feed is not None and self.feed.sizes[0] > self.pbm.top_size * (1 + 1e-9):
            raise ValueError(f"feed.sizes: the top size {self.feed.sizes[0]:g} m exceeds pbm.top_size "
                             f"({self.pbm.top_size:g} m)")
        mill, liner, charge = self.mill, self.liner, self.charge
        names = set(self.materials)
        used = {liner.material}
        if charge.ball_filling > 0:
            used.add(charge.ball_material)
        if charge.ore_filling > 0:
            used.add(charge.ore_material)
        for pair in self.contacts:
            for m in pair.pair:
                if m not in names:
                    raise ValueError(f"contacts: material {m!r} of pair {list(pair.pair)} is never defined; "
                                     f"define [materials.{m}] or use one of {sorted(names)}")
        for m in sorted(used):
            if m not in names:
                raise ValueError(f"material {m!r} is used but never defined: add [materials.{m}]")
        bodies = sorted(used - {liner.material})
        have = {frozenset(p.pair) for p in self.contacts}
        for a in bodies:
            for b in bodies + [liner.material]:
                if frozenset((a, b)) not in have:
                    raise ValueError(f"contacts: no pair for ({a!r}, {b!r}); add [[contacts]] pair = [\"{a}\", "
                                     f"\"{b}\"] with restitution, friction and rolling_friction")
        if liner.type in ("lifters", "wave"):
            if not 0 <= liner.height < 0.25 * mill.diameter:
                raise ValueError(f"liner.height = {liner.height:g} m is invalid: lifters must be lower than a quarter "
                                 f"of the diameter ({0.25 * mill.diameter:g} m)")
            if liner.type == "lifters" and liner.count > 0:
                spacing = math.pi * (mill.diameter - 2 * liner.height) / liner.count - liner.top_width
                d_max = max(charge.ball_sizes) if charge.ball_filling > 0 else 0.0
                if d_max > 0 and spacing < d_max:
                    raise ValueError(f"charge.ball_sizes: a ball of {d_max * 1e3:g} mm does not fit between the "
                                     f"{liner.count} lifters (gap {spacing * 1e3:.3g} mm at their tips)")
        # Rodriguez et al. 2018: a periodic slice at least three ball diameters long (the largest rock in an AG mill)
        d_big, what = ((max(charge.ball_sizes), "ball") if charge.ball_filling > 0
                       else (charge.ore_size_range[1], "rock"))
        sl = mill.slice_length
        if sl is not None:
            if sl < 3 * d_big:
                raise ValueError(f"mill.slice_length = {sl:g} m is invalid: a periodic slice must be at least three "
                                 f"{what} diameters long ({3 * d_big:g} m; Rodriguez et al. 2018)")
            if sl > mill.length:
                raise ValueError(f"mill.slice_length = {sl:g} m is longer than mill.length = {mill.length:g} m")
        if self.breakage is not None:
            self._check_breakage(names)
        kind, value = parse_speed("operation.speed", self.operation.speed)
        phi = value if kind == "fraction" else value / self.critical_speed_rpm()
        if not 0.0 < phi <= 1.5:
            raise ValueError(f"operation.speed = {self.operation.speed!r} is {phi:.3g} of critical: it must lie in "
                             f"(0, 1.5] of critical")
        return self

    def _check_breakage(self, names):
        b, charge = self.breakage, self.charge
        for material in list(b.ores) + list(b.moduli):
            if material not in names:
                raise ValueError(f"breakage: material {material!r} is not defined; valid: {sorted(names)}")
        if charge.ball_filling > 0 and charge.ball_material in b.ores:
            raise ValueError(f"breakage.ores.{charge.ball_material}: the balls are made of {charge.ball_material!r}; "
                             f"only rocks break: name the rocks' material ({charge.ore_material!r})")
        if charge.ore_filling <= 0:
            raise ValueError("breakage needs rocks: charge.ore_filling is 0")
        if charge.ore_material not in b.ores:
            raise ValueError(f"breakage.ores has no ore for the rocks' material {charge.ore_material!r}: add "
                             f"{charge.ore_material} = \"seed002-sag-ore\" (or another ore of millsim ores)")
        if b.min_fragment_size is not None and b.min_fragment_size > charge.ore_size_range[0] * (1 + 1e-9):
            raise ValueError(f"breakage.min_fragment_size = {b.min_fragment_size * 1e3:.4g} mm is invalid: it must "
                             f"not exceed the smallest rock ({charge.ore_size_range[0] * 1e3:.4g} mm), or fragments "
                             f"would be larger than rocks that are whole")

    # --- derived quantities
    def critical_speed_rpm(self):
        """N_c = 60/(2 pi) sqrt(2 g / D_c), rpm, with D_c the inside-liner diameter or D - d_ball."""
        from millsim.models.power import critical_speed_rpm

        d = self.mill.diameter
        if self.operation.critical_speed_diameter == "minus-ball":
            d -= max(self.charge.ball_sizes)
        return critical_speed_rpm(d)

    def speed_fraction_critical(self):
        kind, value = parse_speed("operation.speed", self.operation.speed)
        return value if kind == "fraction" else value / self.critical_speed_rpm()

    def spin_up_time(self):
        """The drum's spin-up (s): run.spin_up, or for "auto" a quarter revolution, at most the (longest) warm-up."""
        rs = self.run
        if rs.spin_up != "auto":
            return rs.spin_up
        return min(0.25 * 2 * math.pi / abs(self.angular_speed()), rs.longest_warmup)

    def angular_speed(self):
        """Signed angular speed about +z, rad/s (counter-clockwise positive)."""
        omega = self.speed_fraction_critical() * self.critical_speed_rpm() * 2 * math.pi / 60.0
        return omega if self.operation.direction == "counterclockwise" else -omega

    def simulated_length(self):
        return self.mill.slice_length if self.mill.slice_length is not None else self.mill.length

    def with_overrides(self, overrides):
        """A new case with fields replaced by dotted name (see :func:`case_with_overrides`)."""
        return case_with_overrides(self, overrides)

    # --- files
    def resolved_toml(self):
        """The case with every default filled in, units written out, as TOML text."""
        import tomli_w

        return tomli_w.dumps(_with_units(self))


def _with_units(model):
    out = {}
    for name, field in type(model).model_fields.items():
        value = getattr(model, name)
        unit = (field.json_schema_extra or {}).get("unit") if isinstance(field.json_schema_extra, dict) else None
        if value is None:
            continue
        if isinstance(value, BaseModel):
            out[name] = _with_units(value)
        elif isinstance(value, dict):
            out[name] = {k: _with_units(v) if isinstance(v, BaseModel) else format_quantity(v, unit) if unit else v
                         for k, v in value.items()}
        elif isinstance(value, list) and value and isinstance(value[0], BaseModel):
            out[name] = [_with_units(v) for v in value]
        elif unit and isinstance(value, str):
            out[name] = value
        elif unit and isinstance(value, list):
            out[name] = [format_quantity(v, unit) for v in value]
        elif unit:
            out[name] = format_quantity(value, unit)
        elif isinstance(value, tuple):
            out[name] = list(value)
        elif isinstance(value, Path):
            out[name] = str(value)
        else:
            out[name] = value
    return out


def _validated(data, origin):
    """A :class:`Case` from parsed TOML data; errors name the field, the value and the valid range."""
    try:
        return Case.model_validate(data)
    except ValidationError as err:
        raise InputError(validation_message(origin, err)) from None


def load_case(source):
    """A :class:`Case` from a TOML file path or TOML text; errors name the field, the value and the valid range."""
    data, origin, _ = read_toml(source, "case")
    case = _validated(data, origin)
    if case.liner.type == "stl" and isinstance(source, (str, Path)) and origin != "case":
        if not case.liner.stl.is_absolute():
            case.liner.stl = (Path(origin).parent / case.liner.stl).resolve()
    return case


def _set_dotted(data, model_type, name, value):
    """Set ``data[a][b]... = value`` for the dotted field ``name``, checking each part against the schema."""
    parts = name.split(".")
    node, kind = data, model_type
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        where = ".".join(parts[:depth]) or "the case"
        if isinstance(kind, type) and issubclass(kind, BaseModel):
            if part not in kind.model_fields:
                raise InputError(f"override {name!r}: {part!r} is not a field of {where}; valid fields: "
                                 f"{', '.join(kind.model_fields)}")
            annotation = kind.model_fields[part].annotation
            sub = _model_in(annotation)
            if last:
                _put(node, part, value)
                return
            node = node.setdefault(part, {} if sub is not list else [])
            if sub is list:
                item = _list_item_model(annotation)
            kind = sub if sub is not None else annotation
            if sub is None:
                raise InputError(f"override {name!r}: {where}.{part} is a value, not a section")
        elif kind is dict:  # materials.NAME
            node = node.setdefault(part, {})
            kind = Material
            if last:
                raise InputError(f"override {name!r}: name a field of the material, e.g. {name}.density")
        elif kind is list:  # contacts.K
            if not part.isdigit() or int(part) >= len(node):
                raise InputError(f"override {name!r}: {part!r} is not a contact pair index; valid: 0 to "
                                 f"{len(node) - 1}")
            node = node[int(part)]
            kind = item
            if last:
                raise InputError(f"override {name!r}: name a field of the list entry, e.g. {name}."
                                 f"{next(iter(item.model_fields))}")


def _list_item_model(annotation):
    annotation = _without_none(annotation)
    return next(a for a in annotation.__args__ if isinstance(a, type) and issubclass(a, BaseModel))


def _without_none(annotation):
    """``X`` of an optional field ``X | None``; the annotation itself otherwise."""
    args = getattr(annotation, "__args__", None)
    if args and type(None) in args and getattr(annotation, "__origin__", None) is None:
        rest = [a for a in args if a is not type(None)]
        if len(rest) == 1:
            return rest[0]
    return annotation


def _model_in(annotation):
    """What a field holds, for walking dotted names: a section model, dict (materials), list (contacts) or None."""
    annotation = _without_none(annotation)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    origin = getattr(annotation, "__origin__", None)
    if origin is dict:
        return dict
    if origin is list and any(isinstance(a, type) and issubclass(a, BaseModel) for a in annotation.__args__):
        return list
    return None


def _put(node, key, value):
    if value is None:
        node.pop(key, None)  # back to the default
    else:
        node[key] = list(value) if isinstance(value, tuple) else value


def case_with_overrides(case, overrides):
    """``case`` with fields replaced by dotted name, validated as a case file is (units written as in the file).

    ``{"operation.speed": "80 %Nc", "charge.ball_sizes": ["40 mm"], "materials.steel.density": "7850 kg/m3",
    "contacts.0.friction": 0.3, "run.seed": 3}``; None restores a field's default. An unknown name or an
    invalid value is refused naming the field and what is valid.
    """
    import copy

    if not hasattr(overrides, "items"):
        raise InputError(f"overrides = {overrides!r} is invalid: give a mapping of dotted field names to values")
    data = copy.deepcopy(_with_units(case))
    given = set(overrides)
    # fields that validation derives from others: a resolved case states them, an override recomputes them
    if "liner.face_angle" in given and "liner.base_width" not in given:
        data.get("liner", {}).pop("base_width", None)
    if data.get("charge", {}).get("ball_charge") == "seasoned" or overrides.get("charge.ball_charge") == "seasoned":
        for derived in ("ball_sizes", "ball_mass_fractions"):
            if f"charge.{derived}" not in given:
                data.get("charge", {}).pop(derived, None)
    for name, value in overrides.items():
        if not isinstance(name, str) or not name:
            raise InputError(f"override {name!r} is invalid: field names are dotted strings, e.g. 'operation.speed'")
        _set_dotted(data, Case, name, value)
    return _validated(data, "overrides " + ", ".join(f"{k}={v!r}" for k, v in overrides.items()))


def case_json_schema():
    """The JSON Schema of case files (``millsim schema``)."""
    return Case.model_json_schema()
