"""An outcome world that sim_lookahead's forward model does not share.

In the study's cell (``push_sim.sim_cell.SimCell``) every object of a heap has
the heap's friction, the sim's nominal density clipped to its mass bounds, and
restitution 0: exactly what ``push_lookahead.forward_model.PushForwardModel``
assumes (its friction ensemble spans the heap prior). :class:`HeldoutCell` is the
same cell (the same bin, meshes, camera and the same simulated YuMi, whose closed
fingers push with the arm's position control) in which every object gets its own
dynamics, drawn by :func:`object_dynamics` independently of anything the model uses:

- lateral friction ~ U(0.3, 1.0) per object (the model's ensemble is the fixed
  0.45, 0.6, 0.75 for every object; this range contains it and reaches past both
  ends: slippery plastics to rubbery packaging). pybullet multiplies the two bodies'
  coefficients, so object-object contacts get mu_i * mu_j and object-bin contacts
  mu_i * mu_bin, mu_bin the heap's U(0.4, 0.8) draw of Algorithm 1;
- mass = the sim's nominal mass (400 kg/m^3, clipped to 0.01..0.5 kg) times a
  log-uniform factor in [1/3, 3] (densities 133 to 1200 kg/m^3: foam to
  water-filled), floored at 5 g for the solver; the inertia is scaled by the same
  factor (pybullet's own inertia of the body times the factor: a uniformly denser or
  lighter body), so the centre of mass stays put;
- restitution ~ U(0, 0.5) per object, with the bin's restitution set to 1 (pybullet
  multiplies restitutions too, so an object's draw is its restitution against the
  bin; the model's objects and bin have 0).

The draws are a pure function of (``HeldoutDynamics.seed``, the heap's sim seed
``HeapState.seed``, the object id): the same heap gets the same dynamics in any
process, after every ``restore`` (so Algorithm 1's grasps and every rollout see
them), different objects get different ones. Ground truth (``SimCell.ground_truth``)
reads masses from pybullet, so the study's quality metric sees the drawn masses.
What the planner gets is unchanged: ``rollout.scene_from_ground_truth`` passes only
geometry (meshes, centres of mass, footprints, heights) and the cloud is rendered
from the same poses, so none of the draws can reach the forward model.
"""

from dataclasses import dataclass, replace
import math

import numpy as np
from push_experiment.config import StudyConfig
from push_experiment.rollout import StudyWorld
from push_sim import heap as sim_heap
from push_sim.objects import mass_properties
from push_sim.sim_cell import SimCell
import pybullet

#: First word of every draw's seed (keeps these streams apart from the study's).
DYNAMICS_KEY = 0x48454C44       # 'HELD'


@dataclass(frozen=True)
class HeldoutDynamics:
    """Distributions of the per-object dynamics of :class:`HeldoutCell`.

    Attributes
    ----------
    seed : int
        Seed of the draws (the study's master seed).
    friction_range : tuple of 2 float
        Lateral friction, uniform per object.
    mass_scale_range : tuple of 2 float
        Factor on the nominal mass, log-uniform per object.
    min_mass : float
        Floor of the drawn mass, kg.
    restitution_range : tuple of 2 float
        Restitution, uniform per object.
    bin_restitution : float
        Restitution of the bin (multiplies the objects').
    """

    seed: int = 0
    friction_range: tuple = (0.3, 1.0)
    mass_scale_range: tuple = (1.0 / 3.0, 3.0)
    min_mass: float = 0.005
    restitution_range: tuple = (0.0, 0.5)
    bin_restitution: float = 1.0

    def __post_init__(self) -> None:
        for name in ('friction_range', 'mass_scale_range', 'restitution_range'):
            lo, hi = (float(v) for v in getattr(self, name))
            if not 0.0 <= lo <= hi or (name == 'mass_scale_range' and lo <= 0.0):
                raise ValueError(f'expected {name} (lo, hi) with 0 <= lo <= hi '
                                 f'(lo > 0 for the mass scale), got {getattr(self, name)}')
            object.__setattr__(self, name, (lo, hi))
        if int(self.seed) < 0:
            raise ValueError(f'expected a non-negative seed, got {self.seed}')


def object_dynamics(dynamics: HeldoutDynamics, heap_seed: int, object_id: int) -> dict:
    """The drawn ``friction``, ``mass_scale`` and ``restitution`` of one object."""
    rng = np.random.default_rng([DYNAMICS_KEY, int(dynamics.seed), int(heap_seed),
                                 int(object_id)])
    lo, hi = dynamics.mass_scale_range
    return {'friction': float(rng.uniform(*dynamics.friction_range)),
            'mass_scale': float(math.exp(rng.uniform(math.log(lo), math.log(hi)))),
            'restitution': float(rng.uniform(*dynamics.restitution_range))}


class HeldoutCell(SimCell):
    """A SimCell whose objects carry :func:`object_dynamics` after every load and restore.

    Parameters
    ----------
    config : push_sim.sim_cell.SimConfig, optional
    dynamics : HeldoutDynamics, optional

    Attributes
    ----------
    drawn : dict
        Object id -> the dynamics applied (``friction``, ``mass``, ``restitution``,
        ``mass_scale``) for the heap in the world now.
    """

    def __init__(self, config=None, dynamics: HeldoutDynamics | None = None) -> None:
        self.dynamics = dynamics or HeldoutDynamics()
        self.drawn = {}
        super().__init__(config)

    def load_heap(self, seed: int, n_objects: int | None = None):
        """Drop and settle as SimCell does, apply the drawn dynamics, settle again."""
        super().load_heap(seed, n_objects)
        self.apply_dynamics()
        sim_heap.settle(self.client, list(self.bodies.values()), self.config.heap,
                        self.config.bin.time_step)
        self._remove_escaped()
        self.drawn = {k: v for k, v in self.drawn.items() if k in self.bodies}
        self._state = self.state()
        return self._state

    def restore(self, state) -> None:
        """Rebuild ``state`` exactly (SimCell.restore), then apply its drawn dynamics."""
        super().restore(state)
        self.apply_dynamics()

    def apply_dynamics(self) -> None:
        """Set every object's drawn friction, mass (and inertia) and restitution."""
        c, seed = self.client, self._state.seed
        self.drawn = {}
        for obj_id in sorted(self.bodies):
            draw = object_dynamics(self.dynamics, seed, obj_id)
            mass = mass_properties(self.specs[obj_id], self.config.objects)[0]   # nominal
            new_mass = max(mass * draw['mass_scale'], self.dynamics.min_mass)
            # pybullet's inertia of the loaded body (it computes its own from the
            # collision shapes), scaled with the mass; idempotent
            now = pybullet.getDynamicsInfo(self.bodies[obj_id], -1, physicsClientId=c)
            inertia_diag = (np.asarray(now[2]) * (new_mass / now[0])).tolist()
            pybullet.changeDynamics(self.bodies[obj_id], -1, mass=new_mass,
                                    localInertiaDiagonal=inertia_diag,
                                    lateralFriction=draw['friction'],
                                    restitution=draw['restitution'], physicsClientId=c)
            self.drawn[obj_id] = {**draw, 'mass': float(new_mass)}
        pybullet.changeDynamics(self.bin_body, -1, restitution=self.dynamics.bin_restitution,
                                physicsClientId=c)


class HeldoutStudyWorld(StudyWorld):
    """The study's world (``rollout.StudyWorld``: layout, speeds, kinds) on a HeldoutCell.

    Parameters
    ----------
    config : StudyConfig, optional
    dynamics : HeldoutDynamics, optional
    """

    def __init__(self, config: StudyConfig | None = None,
                 dynamics: HeldoutDynamics | None = None) -> None:
        super().__init__(config)
        sim_config = self.cell.config
        self.cell.close()
        self.cell = HeldoutCell(replace(sim_config), dynamics)
        self.dynamics = self.cell.dynamics
