"""The engine's contact and wall laws, compiled by NVIDIA Warp from the CPU engine's source.

There is one physics source. The law functions of :mod:`vibroseed.engine.contact_laws` (every
contact and rolling law and their dispatcher), of :mod:`vibroseed.engine.walls` (a seed's
overlap with the floor and with a wall of the table) and of :mod:`vibroseed.engine.space` (the
minimum image) are numba functions whose bodies use only arithmetic, comparisons, ``abs``,
``min``, their module's constants and a small *vocabulary* (``Real``, ``Law``, ``Table``, ``f64``,
``sqrt``, ``fma``, ``neg``, ``NAN``, ...). This module takes each function's Python source (numba
keeps it as the dispatcher's ``py_func``), gives it a namespace in which that vocabulary is
Warp's, and hands it to ``wp.func``:

* every scalar is ``wp.float64``, a law (:func:`~vibroseed.engine.contact_laws.pair_law`) a
  vector of ``PAIR_SIZE`` float64 (``Law``, built by :func:`law_vector`), a table (the walls')
  a 2-d float64 array, a seed's index ``wp.int32``;
* the codes a float64 table or law holds (each module's ``FLOAT_CODES``: ``NORMAL_HOOKE``, ...,
  ``WITH_TRAY``) are float64 constants, the column indices integers;
* ``f64(x)`` is a float64 literal (Warp reads a bare ``0.0`` as float32) and ``NAN``,
  ``FOUR_THIRDS`` float64 constants; ``sqrt`` is Warp's (correctly rounded, as the C library's);
* ``fma`` is the C library's ``fma`` (one rounding, as numba's ``llvm.fma``) and ``neg`` C's unary
  minus (Warp's own is ``0 - x``, which loses the sign of a zero), native functions.

The functions call each other through that namespace, so the Warp versions call Warp versions.
A kernel that calls them must be compiled with :data:`MODULE_OPTIONS` (``fuse_fp`` off, so the
compiler contracts no multiply-add the source did not write); then both compilers round the same
operations in the same order and give the same bits (``tests/test_warp_laws.py`` checks every
law). A new law function is one name in :data:`SOURCES`.
"""

import math
import types

from ..engine import contact_laws, space, walls
from . import require_warp

#: The modules whose law functions Warp compiles, with those functions (``pair_law`` reads
#: the numba engine's parameter vector and has a Warp counterpart, :func:`law_vector`).
SOURCES = {
    contact_laws: (
        "dot3",
        "normal_stiffness",
        "damping_coefficient",
        "tangential_coefficients",
        "tangential_history",
        "contact_force",
        "has_rolling",
        "rolling_torque",
    ),
    walls: ("floor_contact", "wall_contact"),
    space: ("minimum_image",),
}
#: Warp module options for every kernel that calls the laws: no contracted multiply-adds (the
#: source writes its FMAs), no adjoint code.
MODULE_OPTIONS = {"fuse_fp": False, "enable_backward": False}

_compiled = None  # the namespace compile_laws builds, once per process


def compile_laws() -> types.SimpleNamespace:
    """The Warp functions of :data:`SOURCES` (attributes by name), ``Law`` (the vector type),
    ``fma``, ``neg`` and ``law_vector``; built once per process."""
    global _compiled
    if _compiled is not None:
        return _compiled
    wp = require_warp()
    wp.set_module_options(MODULE_OPTIONS)

    @wp.func_native("return fma(a, b, c);")
    def fma(a: wp.float64, b: wp.float64, c: wp.float64) -> wp.float64:  # type: ignore[empty-body]
        """``a * b + c`` rounded once (C's ``fma``), as :func:`vibroseed.engine.contact_laws.fma`."""

    @wp.func_native("return -a;")
    def neg(a: wp.float64) -> wp.float64:  # type: ignore[empty-body]
        """``-a`` with the sign bit flipped (Warp's own unary minus is ``0 - a``)."""

    law_type = wp.types.vector(length=contact_laws.PAIR_SIZE, dtype=wp.float64)
    vocabulary = {
        "__name__": __name__,
        "Real": wp.float64,
        "Law": law_type,
        "Flag": wp.bool,
        "Index": wp.int32,
        "Masses": wp.array(dtype=wp.float64),
        "Table": wp.array2d(dtype=wp.float64),
        "f64": wp.float64,
        "sqrt": wp.sqrt,
        "NAN": wp.float64(math.nan),
        "FOUR_THIRDS": wp.float64(contact_laws.FOUR_THIRDS),
        "fma": fma,
        "neg": neg,
    }
    out = types.SimpleNamespace(Law=law_type, fma=fma, neg=neg, law_vector=law_vector)
    for module, names in SOURCES.items():
        ns = dict(vocabulary)
        ns.update({k: v for k, v in vars(module).items() if k.isupper() and type(v) is int})
        ns.update({k: wp.float64(getattr(module, k)) for k in getattr(module, "FLOAT_CODES", ())})
        for name in names:
            source = getattr(module, name).py_func
            copy = types.FunctionType(source.__code__, ns, name, source.__defaults__, source.__closure__)
            copy.__annotations__ = dict(source.__annotations__)
            copy.__doc__ = source.__doc__
            copy.__qualname__ = name
            ns[name] = wp.func(copy)
            setattr(out, name, ns[name])
    _compiled = out
    return out


def law_vector(law: tuple[float, ...]):
    """A law block (``PAIR_SIZE`` floats, as :func:`~vibroseed.engine.contact_laws.linear_law`
    or ``pair_law`` give it) as Warp's ``Law`` vector."""
    return compile_laws().Law(*(float(x) for x in law))
