"""Contact models: the Python side of the engine's contact seam, one registry row per model.

A row (:class:`ContactModel`) holds everything vibroseed needs of a model: the keys of its
``[contact.<pair>]`` section (a pydantic model), how a pair's keys resolve into the model's
parameters and pack into the engine's law block (:mod:`vibroseed.engine.contact_laws`, the
``PAIR_*`` columns), its closed-form theory for ``vibroseed contact`` (restitution, contact time,
step advice: :class:`vibroseed.physics.contact_theory.PairReport`), and its LAMMPS
``pair_style granular`` keywords for the bridge. A scenario's pair names its model with
``model = "..."``; :data:`MODELS` maps the name to the row.

Adding a model: its kernel side in :mod:`vibroseed.engine.contact_laws` (codes, law functions,
a branch in each selector), and here one section class, its four functions and one row in
:data:`MODELS`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from pydantic import Field, model_validator

from vibroseed.engine import contact_laws as L
from vibroseed.physics import contact_theory as theory
from vibroseed.scenario.base import Section

#: The parameters a model resolves a pair's keys into (SI units), in the model's own order.
Parameters = tuple[float, ...]


# ------------------------------------------------------------------------- the linear model
class LinearContact(Section):
    """Linear viscoelastic parameters of one pair type (paper eq. 1).

    Either the damping coefficients ``cn``, ``ct`` or a ``restitution`` are
    given; with ``restitution`` both are computed from it with the mass of
    ``[contact] damping_mass`` (the tangential damping gets the same damping
    ratio as the normal one, as the paper's values do).
    """

    model: Literal["linear"] = Field("linear", description="contact model: the paper's linear spring-dashpot")
    kn: float = Field(gt=0.0, description="normal stiffness [N/m]")
    cn: float | None = Field(None, ge=0.0, description="normal damping [N s/m]")
    kt: float = Field(ge=0.0, description="tangential stiffness [N/m]")
    ct: float | None = Field(None, ge=0.0, description="tangential damping [N s/m]")
    friction: float = Field(ge=0.0, description="Coulomb friction coefficient [-]")
    restitution: float | None = Field(None, gt=0.0, le=1.0, description="instead of cn, ct [-]")

    @model_validator(mode="after")
    def _damping_or_restitution(self) -> LinearContact:
        if self.restitution is not None and (self.cn is not None or self.ct is not None):
            raise ValueError(
                f"give either restitution ({self.restitution}) or damping cn/ct ({self.cn}/{self.ct}), not both"
            )
        if self.restitution is None and (self.cn is None or self.ct is None):
            raise ValueError("give both cn and ct [N s/m], or restitution instead")
        return self


def _linear_resolve(pair: LinearContact, damping_mass: float, clamp: bool) -> Parameters:
    """``(kn, cn, kt, ct, friction)``; a restitution becomes damping with ``damping_mass`` [kg]."""
    if pair.restitution is None:
        return pair.kn, float(pair.cn), pair.kt, float(pair.ct), pair.friction
    cn = theory.damping_from_restitution(pair.restitution, pair.kn, damping_mass, clamp)
    zeta = theory.damping_ratio(pair.kn, cn, damping_mass)
    ct = 2.0 * zeta * math.sqrt(pair.kt * damping_mass)
    return pair.kn, cn, pair.kt, ct, pair.friction


def _linear_pack(params: Parameters) -> Parameters:
    """The engine's law block of the linear model: hooke, velocity damping, linear history."""
    return L.linear_law(*params)


def _linear_report(
    name: str, params: Parameters, seed_mass: float, partner_mass: float | None, timestep: float, clamp: bool
) -> theory.PairReport:
    kn, cn, kt, ct, mu = params
    return theory.pair_report(name, kn, cn, kt, ct, mu, seed_mass, partner_mass, timestep, clamp)


def _linear_lammps(params: Parameters, clamp: bool, number: Callable[[float], str]) -> str:
    """``hooke kn cn`` with ``damping velocity`` (eta_n = cn) and ``linear_history kt ct/cn mu``
    (LAMMPS takes the tangential damping as a ratio to the normal one)."""
    kn, cn, kt, ct, mu = params
    xt = ct / cn if cn > 0 else 0.0
    return (
        f"hooke {number(kn)} {number(cn)} tangential linear_history {number(kt)} {number(xt)} {number(mu)} "
        f"damping velocity rolling none twisting none" + (" limit_damping" if clamp else "")
    )


# ------------------------------------------------------------------------------ the registry
@dataclass(frozen=True)
class ContactModel:
    """One contact model, as the scenario, the engine, ``vibroseed contact`` and the LAMMPS
    bridge see it."""

    name: str
    schema: type[Section]  # the keys of a [contact.<pair>] section of this model
    #: (pair section, mass [kg] for turning a restitution into damping, clamp) -> parameters
    resolve: Callable[[Section, float, bool], Parameters]
    #: parameters -> the engine's law block (PAIR_SIZE values)
    pack: Callable[[Parameters], Parameters]
    #: (pair name, parameters, seed mass, partner mass or None for a wall, step, clamp) -> theory
    report: Callable[..., theory.PairReport]
    #: (parameters, clamp, number formatter) -> LAMMPS "pair_style granular" keywords
    lammps: Callable[[Parameters, bool, Callable[[float], str]], str]


MODELS: dict[str, ContactModel] = {
    "linear": ContactModel("linear", LinearContact, _linear_resolve, _linear_pack, _linear_report, _linear_lammps),
}
