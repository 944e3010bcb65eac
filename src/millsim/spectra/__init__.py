"""Collision energy spectra and the mechanical environment of the charge, by contact class and size class.

Turns the engine's collision events into spectra (Tavares & Carvalho section 3.1, Lvov & Chitalov 2021 Figure 13) and
mixing measures (Rodriguez et al. 2018). A :class:`SpectraRecorder` attached to a running simulation bins the
collisions as they arrive; results are xarray Datasets written to netCDF.
"""

from millsim.spectra.classes import (
    COLLISION_ENERGY_BINS,
    CONTACT_CLASSES,
    SPECIFIC_ENERGY_BINS,
    EnergyBins,
    SizeClasses,
    contact_class,
)
from millsim.spectra.io import read_spectra_netcdf, spectra_summary, write_spectra_netcdf, write_spectra_summary
from millsim.spectra.mixing import radial_distribution, section_rsd, unsuccessful_collisions
from millsim.spectra.records import RECORD_DTYPE, make_records, synthetic_records
from millsim.spectra.batcher import SpectraBatcher, default_size_classes
from millsim.spectra.recorder import SpectraRecorder
from millsim.spectra.spectra import MEASURES, SpectraAccumulator, binned_quantile, body_shares, collision_energies
from millsim.spectra.store import spectra_from_store

__all__ = ["CONTACT_CLASSES", "MEASURES", "EnergyBins", "SizeClasses", "contact_class", "COLLISION_ENERGY_BINS",
           "SPECIFIC_ENERGY_BINS", "RECORD_DTYPE", "make_records", "synthetic_records", "SpectraAccumulator",
           "SpectraBatcher", "SpectraRecorder", "binned_quantile", "body_shares", "collision_energies", "spectra_from_store",
           "section_rsd", "radial_distribution", "unsuccessful_collisions", "default_size_classes",
           "write_spectra_netcdf", "read_spectra_netcdf", "spectra_summary", "write_spectra_summary"]
