"""Case files: the TOML description of a mill run (schema, units) and the simulation built from it."""

from importlib import resources

from millsim.case.build import MillModel, build_mill
from millsim.case.schema import Case, case_json_schema, load_case


def default_case_text():
    """The TOML text of the embedded default case (a small lab ball mill slice)."""
    return resources.files("millsim.case").joinpath("data/default_lab_ball_mill.toml").read_text()


def default_grinding_case_text():
    """The embedded case of ``millsim simulate``: the default lab ball mill with a batch [pbm] section."""
    pbm = resources.files("millsim.case").joinpath("data/default_grinding.toml").read_text()
    return default_case_text() + pbm


def default_case():
    return load_case(default_case_text())


__all__ = ["Case", "MillModel", "build_mill", "case_json_schema", "default_case", "default_case_text",
           "default_grinding_case_text", "load_case"]
