"""Lazy re-exports: a package's public names, each imported from its module on first use.

A package that re-exports its submodules' names eagerly imports all of them, and whatever
they import, for any one name; :func:`lazy_exports` gives the package what a module
``__getattr__`` (PEP 562) needs to import only the module of the name asked for, its
``__all__`` and its ``__dir__``. ``from package import name`` works as before.
:func:`lazy_module` is the same for one module a module uses (a compiled kernel, whose
numba costs a command ~0.8 s): imported on the first attribute read that needs it.

Examples
--------
>>> import types
>>> pkg = types.ModuleType("pkg")
>>> ex = lazy_exports(pkg, {"math": "sqrt pi", "json": "dumps"})
>>> ex.names, ex.load("sqrt")(9.0), pkg.sqrt(16.0), "dumps" in ex.dir()
(['dumps', 'pi', 'sqrt'], 3.0, 4.0, True)
>>> m = lazy_module("colorsys", {"ONE_THIRD": 1.0 / 3.0})  # the copy agrees with the module's own
>>> round(m.ONE_THIRD, 6), m.rgb_to_hsv(1.0, 0.0, 0.0), m.loaded
(0.333333, (0.0, 1.0, 1.0), True)
"""

from __future__ import annotations

import importlib
import sys
import types
from dataclasses import dataclass

__all__ = ["LazyExports", "LazyModule", "lazy_exports", "lazy_module"]


@dataclass(frozen=True)
class LazyExports:
    """A package's lazily exported names and the module of each (absolute or relative to the package)."""

    package: types.ModuleType
    where: dict[str, str]

    @property
    def names(self) -> list[str]:
        """The public names, sorted: the package's ``__all__``."""
        return sorted(self.where)

    def load(self, name: str) -> object:
        """``name`` imported from its module and bound on the package (later accesses skip ``__getattr__``)."""
        module = self.where.get(name)
        if module is None:
            raise AttributeError(f"module {self.package.__name__!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module, self.package.__name__), name)
        setattr(self.package, name, value)
        return value

    def dir(self) -> list[str]:
        """The package's names: those bound on it and every lazy one (its ``__dir__``)."""
        return sorted(set(vars(self.package)) | set(self.where))


def lazy_exports(package: types.ModuleType, modules: dict[str, str]) -> LazyExports:
    """The lazy exports of ``package``: ``modules`` maps each module to its names, space-separated.

    Parameters
    ----------
    package : module
        The package (``sys.modules[__name__]``).
    modules : dict of str to str
        Each module (``".exact"``, ``"..geometry"``, ``"math"``) and the public names it defines
        that the package re-exports, separated by spaces.

    Returns
    -------
    LazyExports
        ``names`` for the package's ``__all__``, ``dir`` for its ``__dir__``, ``load`` for its
        module ``__getattr__``.
    """
    return LazyExports(package, {name: module for module, names in modules.items() for name in names.split()})


class LazyModule:
    """A module imported on the first read of one of its attributes (see :func:`lazy_module`)."""

    def __init__(self, name: str, constants: dict[str, object]) -> None:
        self._name = name
        self._constants = dict(constants)

    @property
    def loaded(self) -> bool:
        """Whether the module is imported (by this proxy or anyone else)."""
        return self._name in sys.modules

    def __getattr__(self, attr: str) -> object:
        # Before the module loads, its constants are read from the copy; once it is loaded (a test
        # may monkeypatch one of them on the module) they are the module's own.
        if attr in self._constants and not self.loaded:
            return self._constants[attr]
        return getattr(importlib.import_module(self._name), attr)


def lazy_module(name: str, constants: dict[str, object] | None = None) -> LazyModule:
    """Module ``name``, imported on the first read of an attribute that is not one of ``constants``.

    Parameters
    ----------
    name : str
        The module's absolute name (``"coilpath._chain_kernel"``).
    constants : dict of str to object, optional
        Attributes read without importing it: copies of the module's own values (a test checks
        they agree), e.g. the failure codes a message needs.

    Returns
    -------
    LazyModule
        Its attributes are the module's; ``loaded`` tells whether it is imported.
    """
    return LazyModule(name, constants or {})
