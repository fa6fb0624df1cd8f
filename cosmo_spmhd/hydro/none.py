"""Hydro flavour ``none``: the density pass only, for scenes whose velocity is prescribed.

The gas still has an equation of state, because the sound speed sets the signal
speed of the time step and the Dedner cleaning speed (paper section 3.1.1), but
no momentum or energy equation is integrated.

With ``PrescribedVelocity:density = 'lagrangian'`` the pass runs once, at the start: the
prescribed flows are solenoidal, so the continuity equation keeps every particle's density
(and with it h = eta (m / rho)^(1/3)) at its initial value along its trajectory. The
summation density of the advected arrangement is then never formed; its scatter (14-34 %
on a glass advected by Roberts flow I, the same at every N) no longer enters B = rho (B/rho)
or the supports. h no longer follows rho_SPH, so the grad-h factor is 1.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..kernels import Kernel
from ..particles import GAS_CORE_FIELDS, ParticleStore
from .density import density_pass


# Held fields become restart state, written at full precision; n_ngb keeps its value at
# the held h from the first pass.
_HELD = ("rho", "n_ngb")
LAGRANGIAN_CORE_FIELDS = tuple(replace(s, state=True, output_dtype=None) if s.name in _HELD else s
                               for s in GAS_CORE_FIELDS)


@dataclass(frozen=True)
class DensityOnly:
    kernel: Kernel
    eta: float
    h_tolerance: float
    sound_speed: float  # isothermal c_s = sqrt(gamma (gamma - 1) u), SWIFT's isothermal EoS
    # PrescribedVelocity:density = 'lagrangian': rho and h held from the first pass.
    lagrangian: bool = False

    @property
    def fields(self):
        return LAGRANGIAN_CORE_FIELDS if self.lagrangian else GAS_CORE_FIELDS
    # Fields the density pass reads at neighbours: what ghosts must hold for it.
    ghost_fields = ("pos", "mass")

    @classmethod
    def from_scene(cls, scene) -> "DensityOnly":
        sph = scene["SPH"]
        eos = scene["EoS"]
        gamma = eos.adiabatic_index
        c_s = math.sqrt(gamma * (gamma - 1.0) * eos.isothermal_internal_energy)
        prescribed = scene["Scheme"].velocity == "prescribed"
        return cls(kernel=Kernel.from_name(sph.kernel), eta=sph.resolution_eta,
                   h_tolerance=sph.h_tolerance, sound_speed=c_s,
                   lagrangian=prescribed and scene["PrescribedVelocity"].density == "lagrangian")

    def density(self, store: ParticleStore, box: np.ndarray, pairs, H_limit: np.ndarray) -> int:
        """Iterate h and compute rho, Omega; returns how many particles outran the pair list."""
        n_iter = np.empty(store.n, dtype=np.int64)
        return int(density_pass(self.kernel.kid, self.kernel.gamma, self.eta, self.h_tolerance,
                                store.pos, store.mass, box, pairs.offsets, pairs.nbr,
                                store.h, H_limit, store.rho, store.omega, store.n_ngb, n_iter))

    def hold(self, store: ParticleStore) -> None:
        """After the first pass of a Lagrangian density: h is no longer a function of the
        summation density, so the grad-h correction is absent."""
        store.omega = 1.0

    def sound_speeds(self, store: ParticleStore) -> np.ndarray:
        return np.full(store.n, self.sound_speed)
