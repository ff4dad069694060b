"""Package attributes imported on first use (PEP 562), so that importing a package stays cheap.

``import chase`` and ``import chase.models`` must not import CasADi, matplotlib or the solvers
until something that needs them is used: a scenario file is read and checked without them.
"""
from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any


def lazy_attributes(namespace: dict[str, Any], exports: Mapping[str, str]) -> tuple[Callable[[str], Any],
                                                                                    Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of a package whose ``exports`` map names to their modules.

    Parameters
    ----------
    namespace : dict
        The package's ``globals()``; an attribute is stored there once imported.
    exports : mapping of str to str
        Attribute name to the absolute name of the module that defines it.
    """
    package = namespace["__name__"]

    def __getattr__(name: str) -> Any:
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted({*namespace, *exports})

    return __getattr__, __dir__
