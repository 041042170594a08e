"""Cost functions that take exactly their study's parameters.

Every study ``name`` has a ``name_cost`` with the same parameters (see
:mod:`coilpath.studies`). The parameters and their defaults are written once, on
the study: :func:`same_parameters` gives the cost function the study's signature
(what ``help`` and :func:`inspect.signature` show), and :func:`arguments` binds a
call to it, defaults filled in, so the two cannot drift apart.

Examples
--------
>>> def study(formation=None, *, pitch=0.55):
...     '''A study.'''
>>> @same_parameters(study)
... def study_cost(*args, **kwargs):
...     return arguments(study, args, kwargs)
>>> study_cost(pitch=0.5)
{'formation': None, 'pitch': 0.5}
>>> import inspect
>>> str(inspect.signature(study_cost))
"(formation=None, *, pitch=0.55) -> 'Cost'"
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any, TypeVar

__all__ = ["arguments", "same_parameters"]

F = TypeVar("F", bound=Callable[..., Any])
_SIGNATURES: dict[Callable[..., Any], inspect.Signature] = {}


def _signature(study: Callable[..., Any]) -> inspect.Signature:
    sig = _SIGNATURES.get(study)
    if sig is None:
        sig = _SIGNATURES[study] = inspect.signature(study)
    return sig


def same_parameters(study: Callable[..., Any]) -> Callable[[F], F]:
    """Decorator: the decorated cost function shows the signature of ``study``, returning a ``Cost``.

    The function itself is returned (its module, name and docstring stay its own);
    it should take ``*args, **kwargs`` and pass them through :func:`arguments`.
    """

    def decorate(fn: F) -> F:
        fn.__signature__ = _signature(study).replace(return_annotation="Cost")  # type: ignore[attr-defined]
        return fn

    return decorate


def arguments(study: Callable[..., Any], args: tuple, kwargs: dict[str, Any]) -> dict[str, Any]:
    """A call of ``study`` as keyword arguments in its parameter order, defaults filled in.

    Raises
    ------
    TypeError
        For a call ``study`` itself would refuse (a missing, unknown or repeated
        argument), with Python's own message.
    """
    bound = _signature(study).bind(*args, **kwargs)
    bound.apply_defaults()
    return dict(bound.arguments)
