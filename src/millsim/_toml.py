"""Reading the project's TOML files (cases, sweeps, calibrations): a path or the text itself, and pydantic's
errors as one message that names each field, what is wrong and the value given."""

from __future__ import annotations

import tomllib
from pathlib import Path

from millsim._validation import InputError


def read_toml(source, what):
    """(data, origin, folder) from a TOML file's path or its text; ``what`` names the kind of file in errors
    ("case", "sweep"). ``folder`` is the file's (relative paths inside it start there), else the working one."""
    if isinstance(source, Path) or (isinstance(source, str) and "\n" not in source and source.endswith(".toml")):
        path = Path(source)
        if not path.is_file():
            raise InputError(f"{what} file {str(path)!r} does not exist")
        text, origin, folder = path.read_text(), str(path), path.resolve().parent
    else:
        text, origin, folder = source, what, Path.cwd()
    try:
        return tomllib.loads(text), origin, folder
    except tomllib.TOMLDecodeError as err:
        raise InputError(f"{origin} is not valid TOML: {err}") from None


def validation_message(origin, err):
    """A pydantic ``ValidationError`` as one message: a line per invalid field, with the value given."""
    lines = []
    for e in err.errors():
        loc = ".".join(str(p) for p in e["loc"])
        msg = e["msg"].removeprefix("Value error, ")
        got = "" if "input" not in e or isinstance(e["input"], dict) else f" (got {e['input']!r})"
        lines.append(f"  {loc + ': ' if loc else ''}{msg}{got}")
    return f"{origin} has {len(lines)} invalid field(s):\n" + "\n".join(lines)
