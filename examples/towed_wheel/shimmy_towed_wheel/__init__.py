"""Example shimmy model plug-in: a towed caster wheel with a relaxed elastic tyre.

``MODEL`` is the :class:`dynamics.Model` that the ``shimmy.models`` entry point names;
:func:`hopf_speeds` is the closed-form stability boundary of its linearisation (README.md).
"""

from .model import MODEL, PARAMS, characteristic_coefficients, hopf_speeds

__all__ = ["MODEL", "PARAMS", "characteristic_coefficients", "hopf_speeds"]
