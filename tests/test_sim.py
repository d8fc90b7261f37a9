"""The block simulator against PyElastica's own per-rod operators, and its in-place reset."""

import numpy as np
import pytest

from softarm.config import EnvConfig, PhysicsParams
from softarm.sim import N_NODES, BlockArmSimulator, NaiveArmSimulator

CONFIG = EnvConfig()


def random_node_forces(rng, num_arms, steps):
    forces = rng.uniform(-15.0, 15.0, size=(steps, num_arms, N_NODES, 3))
    forces[:, :, 0] = 0.0
    return forces


def test_block_operators_match_pyelastica_per_rod_operators():
    rng = np.random.default_rng(1)
    block = BlockArmSimulator(CONFIG.physics, 3, CONFIG.substeps)
    naive = NaiveArmSimulator(CONFIG.physics, 3, CONFIG.substeps)
    for forces in random_node_forces(rng, 3, 150):
        block.set_forces(forces)
        naive.set_forces(forces)
        block.advance()
        naive.advance()
    assert np.abs(block.positions - block.positions[0, :, :]).max() > 1e-3, "arms should differ"
    np.testing.assert_allclose(block.positions, naive.positions, rtol=0, atol=1e-12)


def test_gravity_is_applied_identically():
    physics = PhysicsParams(gravity=9.81)
    block = BlockArmSimulator(physics, 2, CONFIG.substeps)
    naive = NaiveArmSimulator(physics, 2, CONFIG.substeps)
    zero = np.zeros((2, N_NODES, 3))
    for _ in range(50):
        block.set_forces(zero)
        naive.set_forces(zero)
        block.advance()
        naive.advance()
    assert block.positions[0, -1, 2] < -1e-3, "the tip sags under gravity"
    np.testing.assert_allclose(block.positions, naive.positions, rtol=0, atol=1e-12)


def test_base_stays_clamped_and_arms_are_independent():
    rng = np.random.default_rng(2)
    sim = BlockArmSimulator(CONFIG.physics, 3, CONFIG.substeps)
    rest = sim.positions
    forces = random_node_forces(rng, 3, 60)
    forces[:, 1] = 0.0  # the middle arm is never pushed
    for f in forces:
        sim.set_forces(f)
        sim.advance()
    pos = sim.positions
    np.testing.assert_array_equal(pos[:, 0], rest[:, 0])
    np.testing.assert_allclose(pos[1], rest[1], atol=1e-12)
    assert np.abs(pos[0] - rest[0]).max() > 1e-2


def test_reset_in_place_restores_rest_state_of_chosen_arms_only():
    rng = np.random.default_rng(3)
    sim = BlockArmSimulator(CONFIG.physics, 2, CONFIG.substeps)
    block_id = id(sim.block)
    rest = sim.get_state()
    for f in random_node_forces(rng, 2, 40):
        sim.set_forces(f)
        sim.advance()
    moved = sim.positions
    sim.reset_arms(np.array([0]))
    assert id(sim.block) == block_id
    np.testing.assert_array_equal(sim.positions[0], rest["position_collection"][:, :N_NODES].T)
    np.testing.assert_array_equal(sim.positions[1], moved[1])
    zero = np.zeros((2, N_NODES, 3))
    sim.set_forces(zero)
    sim.advance()
    np.testing.assert_allclose(sim.positions[0], rest["position_collection"][:, :N_NODES].T, atol=1e-12)


def test_get_set_state_continues_bit_identically():
    rng = np.random.default_rng(4)
    forces = random_node_forces(rng, 2, 40)
    a = BlockArmSimulator(CONFIG.physics, 2, CONFIG.substeps)
    for f in forces[:20]:
        a.set_forces(f)
        a.advance()
    b = BlockArmSimulator(CONFIG.physics, 2, CONFIG.substeps)
    b.set_state(a.get_state())
    for f in forces[20:]:
        for sim in (a, b):
            sim.set_forces(f)
            sim.advance()
    np.testing.assert_array_equal(a.positions, b.positions)


@pytest.mark.parametrize("name", ["length", "radius", "density", "youngs_modulus", "dt"])
def test_non_positive_physics_parameters_are_rejected_by_name(name):
    with pytest.raises(ValueError, match=f"physics.{name}"):
        PhysicsParams(**{name: 0.0})
