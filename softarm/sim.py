"""PyElastica simulators of B soft arms.

:class:`BlockArmSimulator` is what the environments use: B Cosserat rods in one PyElastica
simulator, which PyElastica packs into one memory block at ``finalize``; the boundary
condition, the forcing and the damping are each one vectorised operator on that block
(the :class:`BlockOperators` mixin), so the Python work per step does not grow with B.

:class:`NaiveArmSimulator` is the way public PyElastica RL environments are built: one
simulator per arm with PyElastica's own per-rod operators. It is the benchmark baseline
and the reference the block operators are tested against.

Both expose the same interface: ``set_forces(node_forces)`` holds a force per node for the
next control step (zero-order hold), ``advance()`` integrates one control step, ``positions``
reads node positions, ``reset_arms(mask)`` writes the rest state of some arms in place.
"""

from __future__ import annotations

import numpy as np
from elastica import (
    AnalyticalLinearDamper,
    BaseSystemCollection,
    Constraints,
    CosseratRod,
    Damping,
    Forcing,
    NoForces,
    OneEndFixedBC,
    PositionVerlet,
)

from softarm.config import N_ELEMENTS, PhysicsParams

N_NODES = N_ELEMENTS + 1
"""Nodes of the paper's rod (``physics.n_elements`` + 1 in general)."""


def make_rod(physics: PhysicsParams) -> CosseratRod:
    """A straight rod of ``physics.n_elements`` elements along +x from the origin, normal +z."""
    return CosseratRod.straight_rod(
        n_elements=physics.n_elements,
        start=np.zeros(3),
        direction=np.array([1.0, 0.0, 0.0]),
        normal=np.array([0.0, 0.0, 1.0]),
        base_length=physics.length,
        base_radius=physics.radius,
        density=physics.density,
        youngs_modulus=physics.youngs_modulus,
        shear_modulus=physics.shear_modulus,
    )


class BlockOperators:
    """Simulator mixin: clamp, forcing and damping as one operator each on the rod block.

    Mixed into a ``BaseSystemCollection`` after all rods are appended; at ``finalize`` it
    finds the memory block PyElastica built and registers its operators in the same
    feature groups (and order) that ``Constraints``, ``Forcing`` and ``Damping`` use.
    """

    block_physics: PhysicsParams

    def __init__(self) -> None:
        super().__init__()
        self._feature_group_finalize.append(self._finalize_block_operators)

    def _finalize_block_operators(self) -> None:
        (block,) = list(self.final_systems())
        self.block = block
        n_rods = block.n_rods
        n_nodes = self.block_physics.n_elements + 1
        # Rods sit in the block at a fixed stride (their nodes, elements and Voronoi points
        # plus the ghosts between rods), so per-arm views are strided views, not copies.
        stride = int(block.start_idx_in_rod_nodes[1]) if n_rods > 1 else n_nodes + 1
        assert np.all(np.diff(block.start_idx_in_rod_nodes[:n_rods]) == stride)
        assert np.all(np.diff(block.start_idx_in_rod_elems[:n_rods]) == stride)
        self.rod_stride = stride
        self.arm_positions = rod_view(block.position_collection, n_rods, stride, n_nodes)
        """[3, B, n_nodes] view of the node positions."""
        self.arm_directors = rod_view(block.director_collection, n_rods, stride, n_nodes - 1)
        """[3, 3, B, n_elements] view of the element directors."""
        self.arm_forces = rod_view(block.external_forces, n_rods, stride, n_nodes)
        self.base_position = rod_view(block.position_collection, n_rods, stride, 1)
        self.base_velocity = rod_view(block.velocity_collection, n_rods, stride, 1)
        self.base_directors = rod_view(block.director_collection, n_rods, stride, 1)
        self.base_omega = rod_view(block.omega_collection, n_rods, stride, 1)
        self.fixed_position = self.base_position.copy()
        self.fixed_directors = self.base_directors.copy()
        self.hold_forces = np.zeros((3, n_rods, n_nodes))
        self.gravity_forces = np.zeros((3, n_rods, n_nodes))
        self.gravity_forces[2] = -self.block_physics.gravity * rod_view(block.mass, n_rods, stride, n_nodes)
        self.damping_factor = np.exp(-self.block_physics.damping * self.block_physics.dt)

        self._feature_group_synchronize.append_id(self)
        self._feature_group_synchronize.add_operators(self, [self._apply_forces])
        self._feature_group_constrain_values.append_id(self)
        self._feature_group_constrain_values.add_operators(self, [self._clamp_values])
        self._feature_group_constrain_rates.append_id(self)
        self._feature_group_constrain_rates.add_operators(self, [self._clamp_rates])
        self._feature_group_damping.append_id(self)
        self._feature_group_damping.add_operators(self, [self._dampen])

    def _apply_forces(self, time: np.float64) -> None:
        self.arm_forces += self.hold_forces

    def _clamp_values(self, time: np.float64) -> None:
        self.base_position[...] = self.fixed_position
        self.base_directors[...] = self.fixed_directors

    def _clamp_rates(self, time: np.float64) -> None:
        self.base_velocity[...] = 0.0
        self.base_omega[...] = 0.0

    def _dampen(self, time: np.float64) -> None:
        self.block.velocity_collection *= self.damping_factor
        self.block.omega_collection *= self.damping_factor


def rod_view(array: np.ndarray, n_rods: int, stride: int, width: int) -> np.ndarray:
    """Writable view [..., n_rods, width] of the first ``width`` columns of each rod."""
    *lead, _ = array.shape
    step = array.strides[-1]
    return np.lib.stride_tricks.as_strided(
        array, shape=(*lead, n_rods, width), strides=(*array.strides[:-1], stride * step, step)
    )


class _BlockCollection(BaseSystemCollection, BlockOperators):
    pass


class _RodCollection(BaseSystemCollection, Constraints, Forcing, Damping):
    pass


class _HeldNodeForces(NoForces):
    """Per-rod forcing: adds a held (3, n_nodes) force array to the rod's nodes."""

    def __init__(self, forces: np.ndarray) -> None:
        super().__init__()
        self.forces = forces

    def apply_forces(self, system: CosseratRod, time: float = 0.0) -> None:
        system.external_forces += self.forces


class BlockArmSimulator:
    """B arms in one PyElastica simulator (one memory block)."""

    def __init__(self, physics: PhysicsParams, num_arms: int, substeps: int) -> None:
        if num_arms < 1:
            raise ValueError(f"num_arms must be >= 1, got {num_arms}")
        self.physics = physics
        self.num_arms = num_arms
        self.substeps = substeps
        self.n_nodes = physics.n_elements + 1
        self.collection = _BlockCollection()
        self.collection.block_physics = physics
        for _ in range(num_arms):
            self.collection.append(make_rod(physics))
        self.collection.finalize()
        self.block = self.collection.block
        self.stepper = PositionVerlet()
        self.time = np.float64(0.0)
        self._arrays = state_arrays(self.block)
        self._rest = {name: array.copy() for name, array in self._arrays.items()}
        self._rod_slices = self._per_rod_slices()

    def _per_rod_slices(self) -> dict[int, list[slice]]:
        block, n = self.block, self.num_arms
        starts = {
            block.n_nodes: (block.start_idx_in_rod_nodes, block.end_idx_in_rod_nodes),
            block.n_elems: (block.start_idx_in_rod_elems, block.end_idx_in_rod_elems),
            block.n_voronoi: (block.start_idx_in_rod_voronoi, block.end_idx_in_rod_voronoi),
        }
        return {
            size: [slice(int(lo[b]), int(hi[b]) if b < n - 1 else size) for b in range(n)]
            for size, (lo, hi) in starts.items()
        }

    def set_forces(self, node_forces: np.ndarray) -> None:
        """Hold ``node_forces`` [B, n_nodes, 3] (N) during the next control step."""
        np.add(node_forces.transpose(2, 0, 1), self.collection.gravity_forces, out=self.collection.hold_forces)

    def advance(self) -> None:
        """Integrate one control step of ``substeps`` PositionVerlet steps."""
        dt = np.float64(self.physics.dt)
        for _ in range(self.substeps):
            self.time = self.stepper.step(self.collection, self.time, dt)

    @property
    def positions(self) -> np.ndarray:
        """Node positions [B, n_nodes, 3] (m), a copy."""
        return self.collection.arm_positions.transpose(1, 2, 0).copy()

    def node_positions(self, nodes: np.ndarray) -> np.ndarray:
        """Positions [B, len(nodes), 3] (m) of the given nodes of every arm, a copy."""
        return self.collection.arm_positions[:, :, nodes].transpose(1, 2, 0).copy()

    def reset_arms(self, arms: np.ndarray) -> None:
        """Write the rest state into the arms whose indices are in ``arms``, in place."""
        for b in np.asarray(arms, dtype=np.intp):
            for name, array in self._arrays.items():
                sl = self._rod_slices[array.shape[-1]][b]
                array[..., sl] = self._rest[name][..., sl]

    @property
    def rest_directors(self) -> np.ndarray:
        """[3, 3] directors (rows d1, d2, d3) of every element at rest."""
        return self._rest["director_collection"][..., 0].copy()

    def set_shapes(self, arms: np.ndarray, positions: np.ndarray, directors: np.ndarray) -> None:
        """Write node positions [K, n_nodes, 3] and element directors [K, 3, 3, n_elements] into
        ``arms`` [K] (velocities as they are: call after :meth:`reset_arms` for a shape at rest)."""
        arms = np.asarray(arms, dtype=np.intp)
        self.collection.arm_positions[:, arms] = positions.transpose(2, 0, 1)
        self.collection.arm_directors[:, :, arms] = directors.transpose(1, 2, 0, 3)

    def get_state(self) -> dict[str, np.ndarray]:
        """Copies of every state array (for checkpoints)."""
        return {name: array.copy() for name, array in self._arrays.items()} | {"time": np.array(self.time)}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        for name, array in self._arrays.items():
            array[...] = state[name]
        self.time = np.float64(state["time"])


def state_arrays(block: CosseratRod) -> dict[str, np.ndarray]:
    """Every float per-node, per-element and per-Voronoi array of a rod block, by name."""
    sizes = {block.n_nodes, block.n_elems, block.n_voronoi}
    return {
        name: value
        for name, value in vars(block).items()
        if isinstance(value, np.ndarray) and value.ndim >= 1 and value.shape[-1] in sizes and value.dtype.kind == "f"
    }


class NaiveArmSimulator:
    """B arms, one PyElastica simulator each, with PyElastica's per-rod operators."""

    def __init__(self, physics: PhysicsParams, num_arms: int, substeps: int) -> None:
        self.physics = physics
        self.num_arms = num_arms
        self.substeps = substeps
        self.stepper = PositionVerlet()
        self.collections: list[_RodCollection] = []
        self.rods: list[CosseratRod] = []
        self.held: list[np.ndarray] = []
        self.n_nodes = n_nodes = physics.n_elements + 1
        for _ in range(num_arms):
            collection = _RodCollection()
            rod = make_rod(physics)
            collection.append(rod)
            collection.constrain(rod).using(OneEndFixedBC, constrained_position_idx=(0,), constrained_director_idx=(0,))
            held = np.zeros((3, n_nodes))
            collection.add_forcing_to(rod).using(_HeldNodeForces, held)
            collection.dampen(rod).using(
                AnalyticalLinearDamper, uniform_damping_constant=physics.damping, time_step=physics.dt
            )
            collection.finalize()
            self.collections.append(collection)
            self.rods.append(rod)
            self.held.append(held)
        self.gravity = np.zeros((3, n_nodes))
        self.gravity[2] = -physics.gravity * self.rods[0].mass
        self.time = np.float64(0.0)
        self._arrays = [state_arrays(next(c.final_systems())) for c in self.collections]
        self._rest = [{k: v.copy() for k, v in arrays.items()} for arrays in self._arrays]

    def reset_arms(self, arms: np.ndarray) -> None:
        for b in np.asarray(arms, dtype=np.intp):
            for name, array in self._arrays[b].items():
                array[...] = self._rest[b][name]

    @property
    def rest_directors(self) -> np.ndarray:
        return self._rest[0]["director_collection"][..., 0].copy()

    def set_shapes(self, arms: np.ndarray, positions: np.ndarray, directors: np.ndarray) -> None:
        for b, pos, dirs in zip(np.asarray(arms, dtype=np.intp), positions, directors):
            self.rods[b].position_collection[...] = pos.T
            self.rods[b].director_collection[...] = dirs

    def get_state(self) -> dict[str, np.ndarray]:
        state = {f"{b}.{k}": v.copy() for b, arrays in enumerate(self._arrays) for k, v in arrays.items()}
        return state | {"time": np.array(self.time)}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        for b, arrays in enumerate(self._arrays):
            for name, array in arrays.items():
                array[...] = state[f"{b}.{name}"]
        self.time = np.float64(state["time"])

    def set_forces(self, node_forces: np.ndarray) -> None:
        for b, held in enumerate(self.held):
            held[...] = node_forces[b].T + self.gravity

    def advance(self) -> None:
        dt = np.float64(self.physics.dt)
        for collection in self.collections:
            time = self.time
            for _ in range(self.substeps):
                time = self.stepper.step(collection, time, dt)
        self.time = time

    @property
    def positions(self) -> np.ndarray:
        return np.stack([rod.position_collection.T for rod in self.rods]).copy()

    def node_positions(self, nodes: np.ndarray) -> np.ndarray:
        return np.stack([rod.position_collection[:, nodes].T for rod in self.rods])
