"""Reading one of the VR side's YAML files (scenes/*.yaml, tours/*.yaml): the parsed data, or
the file's own error type naming the problem and the fix (a missing file, bad YAML)."""
from __future__ import annotations

import os
from typing import Any

import yaml


def read_yaml(path: str | os.PathLike, kind: str, folder: str, error: type[Exception]) -> Any:
    """yaml.safe_load of `path`; raises `error` for a missing file (naming `folder`/*.yaml, where
    the shipped `kind` files are) or a syntax error."""
    p = os.fspath(path)
    try:
        with open(p, encoding="utf-8") as f:
            return yaml.safe_load(f)
    except FileNotFoundError:
        raise error(f"{p}: no such {kind} file; give a path to {folder}/*.yaml") from None
    except yaml.YAMLError as problem:
        raise error(f"{p}: not valid YAML ({problem}); fix the syntax") from None
