"""Names that become file or directory names (detection names, suite sequence keys, presets).

A name is one path component: it may not be empty, contain a separator, start with a dot
(``.``, ``..`` and hidden files), or hold control characters, so it can never point outside the
folder it is joined to.
"""

from __future__ import annotations

import re

from horizon_bench.core.errors import InvalidParameterError

_NAME = re.compile(r"^[A-Za-z0-9_+=@,-][A-Za-z0-9_.+=@,-]{0,127}$")


def check_name(field: str, value: object) -> str:
    """Return ``value`` if it is a safe single path component, else raise naming ``field``."""
    if not isinstance(value, str) or not _NAME.match(value) or ".." in value:
        raise InvalidParameterError(
            field,
            value,
            "must be a name, not a path: 1-128 of A-Z a-z 0-9 _ . + = @ , -, not starting with '.', without '..'",
        )
    return value
