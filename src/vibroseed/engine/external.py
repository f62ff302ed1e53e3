"""External forces: the engine's seam for force-and-contact providers (the suction plate is one).

A provider adds a force and a torque to every seed each step, after the drift and before the
contacts, from the same predicted velocities the contacts' dashpots see; the force sweep adds
them to the seeds' contact forces. The engine knows nothing of what a provider models. It calls
:func:`external_forces` on the provider's arrays, a named tuple, and numba selects the
provider's kernel by the tuple's *type* when it compiles the time loop: no code number, no
branch per step, and the loop compiled for one provider is cached like any other kernel.

A provider is three things, all in its own module (:mod:`vibroseed.metering.suction_plate` is
the example):

1. a named tuple of its arrays, with the fields ``ext_force`` and ``ext_torque`` ((N, 3) [N]
   and [N m], which it fills every step; the sweep adds them to the seeds' forces unless they
   are empty), and ``tray_fz`` ((N,) [N]) if it has surfaces carried by the tray: the vertical
   force of those on each seed, whose reaction a dynamic tray feels
   (:func:`external_tray_force`);
2. an implementation of :func:`external_forces` for that tuple type, registered with
   ``numba.extending.overload`` (a function of the argument types that returns the
   implementation for its tuple type and None for any other);
3. a Python class derived from :class:`ExternalProvider` and registered with
   :func:`register_provider`, which owns the arrays, saves and restores them with the engine's
   state, forgets relocated seeds and gives the description that files and figures draw.

A provider must live in an importable module (a package's, not a script's or a test's): the
cache index of the compiled loop names the type of its arrays, and every process that loads
that index imports the module the type comes from.
:mod:`vibroseed.engine.body_force`, a uniform body force, is the smallest provider.

Without a provider the engine passes :class:`NoExternal`, whose implementation does nothing
and whose arrays are empty: the sweep then never reads them. Two providers at once (a mesh tray
under the suction plate) are :class:`CombinedProviders`, whose arrays hold both of theirs.
"""

from __future__ import annotations

from typing import ClassVar, NamedTuple

import numpy as np
from numba import njit, prange, types
from numba.extending import overload


class NoExternal(NamedTuple):
    """No provider: empty external force and torque arrays, which tell the sweep to add nothing."""

    ext_force: np.ndarray  # (0, 3) [N]
    ext_torque: np.ndarray  # (0, 3) [N m]


def external_forces(ext, pos, vel_pred, omega_pred, radius, inv_mass, p, t, tray_z, tray_v, dt_hist, err):
    """The provider's forces on every seed into ``ext.ext_force``, ``ext.ext_torque``.

    ``pos`` [m], ``vel_pred`` [m/s] and ``omega_pred`` [rad/s] are the seeds' positions and
    predicted velocities, ``radius`` [m], ``p`` the engine's parameter vector
    (:mod:`vibroseed.engine.params`, the pair laws included), ``t`` the time [s], ``tray_z``
    [m] and ``tray_v`` [m/s] the tray's height and velocity then (prescribed or dynamic),
    ``dt_hist`` the step [s] by which tangential springs grow (0 when forces are only
    evaluated), ``err`` the engine's error slots (:mod:`vibroseed.engine.codes`).
    Compiled code only: each provider registers its implementation with ``overload``.
    """
    raise NotImplementedError("external_forces runs only inside compiled kernels (numba overload)")


def is_arrays_of(ext, cls) -> bool:
    """Whether the numba type ``ext`` is the named tuple ``cls``: the test an overload of
    :func:`external_forces` makes to claim its provider's arrays."""
    return isinstance(ext, types.BaseNamedTuple) and ext.instance_class is cls


@overload(external_forces, jit_options={"cache": True})
def _no_external(ext, pos, vel_pred, omega_pred, radius, inv_mass, p, t, tray_z, tray_v, dt_hist, err):
    if is_arrays_of(ext, NoExternal):

        def impl(ext, pos, vel_pred, omega_pred, radius, inv_mass, p, t, tray_z, tray_v, dt_hist, err):
            pass

        return impl
    return None


class CombinedArrays(NamedTuple):
    """Two providers at once (a mesh tray under the suction plate): each provider's own arrays,
    and the sums of their forces and torques, which the sweep adds."""

    first: tuple  # the first provider's named tuple
    second: tuple  # the second's
    ext_force: np.ndarray  # (N, 3) [N]: first.ext_force + second.ext_force
    ext_torque: np.ndarray  # (N, 3) [N m]


@njit(cache=True, parallel=True)
def _add_forces(af, at, bf, bt, out_f, out_t):
    """``out = a + b`` for the force and torque arrays of two providers, seed by seed."""
    for i in prange(out_f.shape[0]):
        for c in range(3):
            out_f[i, c] = af[i, c] + bf[i, c]
            out_t[i, c] = at[i, c] + bt[i, c]


@overload(external_forces, jit_options={"cache": True})
def _combined_forces(ext, pos, vel_pred, omega_pred, radius, inv_mass, p, t, tray_z, tray_v, dt_hist, err):
    if not is_arrays_of(ext, CombinedArrays):
        return None

    def impl(ext, pos, vel_pred, omega_pred, radius, inv_mass, p, t, tray_z, tray_v, dt_hist, err):
        external_forces(ext.first, pos, vel_pred, omega_pred, radius, inv_mass, p, t, tray_z, tray_v, dt_hist, err)
        external_forces(ext.second, pos, vel_pred, omega_pred, radius, inv_mass, p, t, tray_z, tray_v, dt_hist, err)
        _add_forces(
            ext.first.ext_force,
            ext.first.ext_torque,
            ext.second.ext_force,
            ext.second.ext_torque,
            ext.ext_force,
            ext.ext_torque,
        )

    return impl


def external_tray_force(ext):
    """The vertical force [N] that the provider's surfaces carried by the tray exert on the seeds,
    summed (the seeds' reaction acts on a dynamic tray): the sum of ``ext.tray_fz`` for a
    provider whose arrays have that field ((N,) [N]), 0 for any other.

    Compiled code only (its implementation is chosen by the arrays' type)."""
    raise NotImplementedError("external_tray_force runs only inside compiled kernels (numba overload)")


@overload(external_tray_force, jit_options={"cache": True})
def _external_tray_force(ext):
    if is_arrays_of(ext, CombinedArrays):

        def combined(ext):
            return external_tray_force(ext.first) + external_tray_force(ext.second)

        return combined
    if isinstance(ext, types.BaseNamedTuple) and "tray_fz" in ext.fields:

        def summed(ext):
            total = 0.0
            for i in range(ext.tray_fz.shape[0]):  # in seed order: the same bits for any thread count
                total += ext.tray_fz[i]
            return total

        return summed

    def none(ext):
        return 0.0

    return none


def tray_force_of(arrays) -> float:
    """:func:`external_tray_force` of a provider's arrays, from Python."""
    if isinstance(arrays, CombinedArrays):
        return tray_force_of(arrays.first) + tray_force_of(arrays.second)
    fz = getattr(arrays, "tray_fz", None)
    return 0.0 if fz is None else float(sum(fz.tolist()))


class ExternalProvider:
    """What the engine asks of an installed provider (see the module docstring).

    Subclasses set :attr:`name` (the key of the registry and of saved states) and implement
    the methods below.
    """

    #: registry key, stored in the engine's state as ``external``
    name: ClassVar[str] = ""

    @property
    def arrays(self) -> NamedTuple:
        """The named tuple the compiled kernels take (fields ``ext_force``, ``ext_torque`` and the
        provider's own)."""
        raise NotImplementedError

    def state(self) -> dict[str, np.ndarray]:
        """The provider's arrays for the engine's state (keys unique to the provider)."""
        raise NotImplementedError

    @classmethod
    def from_state(cls, st: dict) -> ExternalProvider:
        """The provider in the state ``st`` (the engine's, holding :meth:`state`'s keys)."""
        raise NotImplementedError

    def forget(self, seeds: np.ndarray) -> None:
        """Relocated seeds: their force, torque and any contact history with the provider zeroed."""
        raise NotImplementedError

    @property
    def description(self):
        """What files and figures draw (:mod:`vibroseed.io.paraview`), or None."""
        return None

    def check_engine(self, eng) -> None:
        """Raise ValueError if the provider cannot work in ``eng`` (called when it is installed);
        by default anything goes."""

    def explain_overlap(self, eng, seeds: tuple[int, ...]) -> str | None:
        """Why ``seeds`` overlap beyond ``run.max_overlap`` and what to change, when the provider's
        surface is the cause (the engine's error then says this instead of blaming the
        stiffness); None: not the provider's doing."""
        return None


#: provider name -> class; filled by :func:`register_provider` as provider modules are imported
PROVIDERS: dict[str, type[ExternalProvider]] = {}


def register_provider(cls: type[ExternalProvider]) -> type[ExternalProvider]:
    """Class decorator: make ``cls`` restorable from saved states by its :attr:`~ExternalProvider.name`."""
    if not cls.name:
        raise ValueError(f"{cls.__name__}: an external force provider needs a name")
    PROVIDERS[cls.name] = cls
    return cls


@register_provider
class CombinedProviders(ExternalProvider):
    """Two providers installed together (``Engine.set_external(CombinedProviders(a, b))``): each
    evaluates its own forces, the sweep adds their sum. Their state keys must differ (each
    provider names its own); the description is both of theirs, as a tuple."""

    name = "combined"

    def __init__(self, first: ExternalProvider, second: ExternalProvider):
        shared = set(first.state()) & set(second.state())
        if shared:
            raise ValueError(f"{first.name} and {second.name} share state keys {sorted(shared)}: they cannot combine")
        self.first, self.second = first, second
        n = first.arrays.ext_force.shape[0]
        self._arrays = CombinedArrays(first.arrays, second.arrays, np.zeros((n, 3)), np.zeros((n, 3)))

    @property
    def arrays(self) -> CombinedArrays:
        return self._arrays

    def state(self) -> dict[str, np.ndarray]:
        st = {**self.first.state(), **self.second.state()}
        st["combined"] = np.array([self.first.name.encode(), self.second.name.encode()], dtype="S")
        st["combined_force"] = self._arrays.ext_force.copy()
        st["combined_torque"] = self._arrays.ext_torque.copy()
        return st

    @classmethod
    def from_state(cls, st: dict) -> CombinedProviders:
        a, b = (bytes(x).decode() for x in np.asarray(st["combined"]))
        for name in (a, b):
            if name not in PROVIDERS:
                raise UnknownProviderError(
                    f"the state holds the external force provider {name!r}, which is not registered; import the "
                    "module that defines it before loading the state"
                )
        out = cls(PROVIDERS[a].from_state(st), PROVIDERS[b].from_state(st))
        out._arrays.ext_force[:] = st["combined_force"]
        out._arrays.ext_torque[:] = st["combined_torque"]
        return out

    def forget(self, seeds: np.ndarray) -> None:
        self.first.forget(seeds)
        self.second.forget(seeds)
        self._arrays.ext_force[seeds] = 0.0
        self._arrays.ext_torque[seeds] = 0.0

    @property
    def description(self):
        return tuple(d for d in (self.first.description, self.second.description) if d is not None) or None

    def check_engine(self, eng) -> None:
        self.first.check_engine(eng)
        self.second.check_engine(eng)

    def explain_overlap(self, eng, seeds: tuple[int, ...]) -> str | None:
        return self.first.explain_overlap(eng, seeds) or self.second.explain_overlap(eng, seeds)


class UnknownProviderError(KeyError):
    """A saved state names an external force provider that is not registered."""

    def __str__(self) -> str:
        return str(self.args[0])


def provider_from_state(st: dict) -> ExternalProvider | None:
    """The provider a saved engine state holds (its ``external`` key), or None.

    States saved before the seam (no ``external`` key) always held the suction plate's
    arrays, all zero when there was no plate.
    """
    name = str(st.get("external", "suction_plate" if np.any(st.get("suction_params", 0.0)) else ""))
    if not name:
        return None
    if name not in PROVIDERS:
        known = ", ".join(sorted(PROVIDERS)) or "none"
        raise UnknownProviderError(
            f"the state holds the external force provider {name!r}, which is not registered "
            f"(registered: {known}); import the module that defines it before loading the state"
        )
    return PROVIDERS[name].from_state(st)
