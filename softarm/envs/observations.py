"""What the learners see: the global state s and the agents' observations o_i, as arrays.

The state of B arms with n sections is s = [p_1..p_n, f_1..f_n, g] [B, 6n+3]: the forcing
points' positions, the forces applied at them and the target. Agent i observes o_i: under
``env.observation.kind: full`` (the paper's) every section, reordered around its own (6n+4
entries); under ``local`` with ``neighbours: k`` only the sections within k of it (10+14k).
:class:`~softarm.envs.core.ArmBatch` builds s; the actor networks and the evaluator read it
through these functions.
"""

from __future__ import annotations

import numpy as np

from softarm.config import ObservationParams


def state_dim(n_sections: int) -> int:
    """Width of the state s: section positions p (3n), forces f (3n), goal g (3); the one place it is stated."""
    return 6 * n_sections + 3


def agent_obs_dim(n_sections: int, observation: ObservationParams | None = None) -> int:
    """Width of an agent's observation o_i: under ``full`` (the default) the state's entries,
    reordered, and the agent id (6n+4); under ``local`` with k neighbours 10 + 14k (id, p_i, f_i,
    g, the 2k neighbours' positions and forces, their mask)."""
    if observation is None or observation.kind == "full":
        return state_dim(n_sections) + 1
    observation.check(n_sections)
    return 10 + 14 * observation.neighbours


def neighbour_offsets(k: int) -> tuple[int, ...]:
    """The offsets j - i of the sections a ``local`` agent i observes besides its own, in o_i's order."""
    return (*range(-k, 0), *range(1, k + 1))


def local_observation_layout(n_sections: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Where a ``local`` o_i takes its entries from: (index [n, 9 + 12k], mask [n, 2k]).

    Row i of ``index`` holds the state indices of [p_i, f_i, g, p_{i+d}, f_{i+d}] for d in
    :func:`neighbour_offsets` (the positions of the 2k neighbours, then their forces); a
    neighbour beyond an end of the arm has index 6n+3, one past the state, which the gather
    reads as 0. ``mask[i, m]`` is 1.0 where the m-th neighbour exists, 0.0 where it is padding.
    """
    n = n_sections
    width = state_dim(n)
    p = np.arange(3 * n).reshape(n, 3)
    f = 3 * n + p
    g = np.arange(width - 3, width)
    pad = np.full(3, width)
    rows, masks = [], []
    for i in range(n):
        near = [i + d for d in neighbour_offsets(k)]
        inside = [0 <= j < n for j in near]
        rows.append(
            np.concatenate(
                [p[i], f[i], g]
                + [p[j] if ok else pad for j, ok in zip(near, inside)]
                + [f[j] if ok else pad for j, ok in zip(near, inside)]
            )
        )
        masks.append(inside)
    return np.stack(rows).astype(np.intp), np.array(masks, dtype=np.float64).reshape(n, 2 * k)


def split_state(state: np.ndarray, n_sections: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """State [..., 6n+3] -> positions p [..., n, 3], forces f [..., n, 3], target g [..., 3]."""
    lead = state.shape[:-1]
    n3 = 3 * n_sections
    p = state[..., :n3].reshape(*lead, n_sections, 3)
    f = state[..., n3 : 2 * n3].reshape(*lead, n_sections, 3)
    return p, f, state[..., 2 * n3 :]


def agent_observations(state: np.ndarray, n_sections: int, observation: ObservationParams | None = None) -> np.ndarray:
    """Per-agent observations o_i, ``state`` [B, 6n+3] -> [B, n, :func:`agent_obs_dim`].

    ``full`` (the default): o_i = [id_i, p_i, f_i, g, p_-i, f_-i], [B, n, 6n+4]; p_-i and f_-i
    stack the other agents in increasing index order. ``local`` with k neighbours:
    o_i = [id_i, p_i, f_i, g, p_{i+d}, f_{i+d}, mask_{i+d}] for d in -k..-1, 1..k, [B, n, 10+14k]
    (:func:`local_observation_layout`: zeros and mask 0 beyond the ends). ``id_i = i / (n - 1)``
    (0 when n = 1).
    """
    n = n_sections
    batch = state.shape[0]
    ids = np.arange(n, dtype=state.dtype) / max(n - 1, 1)
    if observation is not None and observation.kind == "local":
        observation.check(n)
        index, mask = local_observation_layout(n, observation.neighbours)
        padded = np.concatenate([state, np.zeros((batch, 1), dtype=state.dtype)], axis=1)
        return np.concatenate(
            [
                np.broadcast_to(ids[None, :, None], (batch, n, 1)),
                padded[:, index],
                np.broadcast_to(mask.astype(state.dtype), (batch, *mask.shape)),
            ],
            axis=-1,
        )
    p, f, g = split_state(state, n)
    others = np.array([[j for j in range(n) if j != i] for i in range(n)], dtype=np.intp).reshape(n, n - 1)
    return np.concatenate(
        [
            np.broadcast_to(ids[None, :, None], (batch, n, 1)),
            p,
            f,
            np.broadcast_to(g[:, None, :], (batch, n, 3)),
            p[:, others].reshape(batch, n, 3 * (n - 1)),
            f[:, others].reshape(batch, n, 3 * (n - 1)),
        ],
        axis=-1,
    )
