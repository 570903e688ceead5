"""Package attributes imported on first use (PEP 562), so that importing one module of a
package does not import every other module its ``__init__`` names: a command's ``--help``
then costs what it uses, not torch and Lightning."""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["lazy_exports"]


def lazy_exports(package: str, exports: Mapping[str, str]) -> Callable[[str], Any]:
    """A module ``__getattr__`` for ``package``: the attribute ``name`` is imported from the
    module ``exports[name]`` when first asked for and kept in the package from then on."""

    def __getattr__(name: str) -> Any:
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        setattr(sys.modules[package], name, value)
        return value

    return __getattr__
