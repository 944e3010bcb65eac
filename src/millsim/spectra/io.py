"""Spectra to disk: netCDF (labelled arrays, with the case they came from) and a JSON summary."""

from __future__ import annotations

import json

import numpy as np

from millsim.io.atomic import atomic_path, write_json_atomic
from millsim.spectra.spectra import MEASURES


def write_spectra_netcdf(ds, path):
    """Write the spectra Dataset to netCDF4 (h5netcdf engine) atomically: a temporary file, then rename."""
    clean = ds.copy()
    clean.attrs = {k: (json.dumps(v) if isinstance(v, (dict, list, tuple)) else v) for k, v in ds.attrs.items()}
    with atomic_path(path) as tmp:
        clean.to_netcdf(tmp, engine="h5netcdf")


def read_spectra_netcdf(path):
    import xarray as xr

    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()


def _num(x):
    x = float(x)
    return None if not np.isfinite(x) else x


def spectra_summary(ds):
    """A plain dict of the headline numbers: energy balance, frequencies, E50/E80/E90 by class."""
    classes = {}
    for c in ds.contact_class.values:
        f = ds.collision_frequency.sel(contact_class=c)
        if float(f) == 0:
            continue
        entry = dict(collision_frequency_per_s=_num(f),
                     collision_frequency_stderr=_num(ds.collision_frequency_stderr.sel(contact_class=c)),
                     dissipation_w=_num(ds.dissipation_rate.sel(contact_class=c, measure="total").sum()))
        for m in ("total", "normal", "shear", "impact"):
            for q in ds["quantile"].values:
                entry[f"E{int(round(100 * q))}_{m}_j"] = _num(ds.energy_percentile_j.sel(contact_class=c, measure=m,
                                                                                          quantile=q))
        classes[str(c)] = entry
    out = dict(energy_balance=_num(ds.attrs["energy_balance"]), net_power_w=_num(ds.attrs["net_power_w"]),
               dissipation_w=_num(ds.attrs["dissipation_w"]), n_batches=int(ds.attrs["n_batches"]),
               sampled_s=_num(ds.attrs["sampled_s"]), energy_split=ds.attrs["energy_split"], measures=list(MEASURES),
               contact_classes=classes)
    if "unsuccessful_share" in ds.attrs:
        out["unsuccessful_share"] = _num(ds.attrs["unsuccessful_share"])
    if "section_rsd" in ds:
        out["section_rsd"] = {str(k): _num(ds.section_rsd.sel(kind=k).mean()) for k in ds.kind.values}
    for key in ("millsim_version", "case", "case_hash", "seed"):
        if key in ds.attrs:
            out[key] = ds.attrs[key] if isinstance(ds.attrs[key], str) else _num(ds.attrs[key])
    return out


def write_spectra_summary(ds, path):
    write_json_atomic(path, spectra_summary(ds))
