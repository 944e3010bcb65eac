"""The ore library: breakage parameter sets from the seeds, each with its source, and one's own ores.

An ore is a TOML file with an ``[ore]`` table (name, description, source) and any of:
``[tavares]`` (e_inf_j_per_kg, d0_mm, phi, sigma, gamma, A, b_prime, optional e_max_ratio),
``[jk]`` (A, b, Axb, ta, ...), ``[drop_weight]`` (size_mm, e50/sigma/e95_kwh_per_t, energies_kwh_per_t).
Library files live in ``millsim/breakage/data``; :func:`load_ore` also takes a path to one's own file.
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from millsim._validation import InputError
from millsim.breakage.fracture_energy import FractureEnergyDistribution


class TavaresParameters(BaseModel):
    """Tavares (UFRJ) model parameters: fracture energy, damage and t10."""

    model_config = ConfigDict(extra="allow")
    e_inf_j_per_kg: float = Field(gt=0)
    d0_mm: float = Field(gt=0)
    phi: float = Field(gt=0)
    sigma: float = Field(gt=0)
    gamma: float = Field(gt=0)
    A: float = Field(gt=0, le=100)
    b_prime: float = Field(gt=0)
    e_max_ratio: float | None = Field(default=None, gt=1)
    e_max_inf_j_per_kg: float | None = Field(default=None, gt=0)

    def distribution(self) -> FractureEnergyDistribution:
        return FractureEnergyDistribution(self.e_inf_j_per_kg, self.d0_mm, self.phi, self.sigma, self.e_max_ratio,
                                          self.e_max_inf_j_per_kg)


class JKParameters(BaseModel):
    model_config = ConfigDict(extra="allow")
    A: float = Field(gt=0, le=100)
    b: float = Field(gt=0)
    Axb: float | None = Field(default=None, gt=0)
    ta: float | None = Field(default=None, gt=0)


class DropWeightData(BaseModel):
    model_config = ConfigDict(extra="allow")
    size_mm: list[float]
    e50_kwh_per_t: list[float] | None = None
    sigma_kwh_per_t: list[float] | None = None
    e95_kwh_per_t: list[float] | None = None
    energies_kwh_per_t: list[list[float]] | None = None

    @model_validator(mode="after")
    def _lengths(self):
        n = len(self.size_mm)
        for name in ("e50_kwh_per_t", "sigma_kwh_per_t", "e95_kwh_per_t", "energies_kwh_per_t"):
            v = getattr(self, name)
            if v is not None and len(v) != n:
                raise ValueError(f"{name} has {len(v)} entries; size_mm has {n}")
        return self


class OreInfo(BaseModel):
    model_config = ConfigDict(extra="allow")
    name: str
    description: str = ""
    source: str


class Ore(BaseModel):
    """One ore of the library."""

    model_config = ConfigDict(extra="forbid")
    ore: OreInfo
    tavares: TavaresParameters | None = None
    jk: JKParameters | None = None
    drop_weight: DropWeightData | None = None

    @property
    def name(self) -> str:
        return self.ore.name


def _library_dir():
    return resources.files("millsim.breakage") / "data"


def list_ores() -> list[str]:
    """Names of the ores shipped with millsim."""
    return sorted(p.name[:-5] for p in _library_dir().iterdir() if p.name.endswith(".toml"))


def load_ore(name_or_path: str | Path) -> Ore:
    """An ore by library name (see :func:`list_ores`) or from a TOML file path."""
    path = Path(name_or_path)
    if path.suffix == ".toml" and path.exists():
        text = path.read_text()
        where = str(path)
    else:
        candidate = _library_dir() / f"{name_or_path}.toml"
        if not candidate.is_file():
            raise InputError(f"ore = {str(name_or_path)!r} is not in the library; valid names: {', '.join(list_ores())} "
                             "(or give the path of a .toml ore file)")
        text = candidate.read_text()
        where = f"library ore {name_or_path}"
    try:
        return Ore.model_validate(tomllib.loads(text))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{where}: not valid TOML: {exc}") from None
    except ValidationError as exc:
        first = exc.errors()[0]
        field = ".".join(str(p) for p in first["loc"])
        raise InputError(f"{where}: field {field} = {first.get('input')!r}: {first['msg']}") from None
