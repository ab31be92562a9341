"""The pointer policy of RL-Seq in PyTorch (imported only when torch is installed).

An attention decoder in the style of Nazari et al. (2018, "Reinforcement Learning for Solving the
Vehicle Routing Problem"), without glimpse: passengers are embedded from static features, a GRU
cell carries the decoder state from the embedding of the last chosen element (the taxi's at step
0), and the pointer scores u_j = v^T tanh(W_s e_j + W_d x_j(t) + W_h h_t) with dynamic features
x_j(t) of the current taxi time and place; served passengers are masked.

For the same policy on any CPU (docs/reproducibility.md) the net computes in float64, its weights
are drawn from NumPy (`init_weights`) and kept on a 2^-16 grid (`snap_weights`, after each
optimiser step), the scores u_j are snapped to that grid before the softmax (equal scores are
true ties: the greedy decode takes the first), and a sampled decode draws its uniforms from NumPy
and inverts the cumulative distribution, so torch's own random streams are never used.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

TIME_SCALE_S = 600.0
N_DYNAMIC = 3
#: Weights and scores are multiples of 2^-GRID_BITS.
GRID_BITS = 16


def snap(x: torch.Tensor) -> torch.Tensor:
    """`x` rounded to the nearest multiple of 2^-GRID_BITS."""
    snapped: torch.Tensor = torch.round(x * 2**GRID_BITS) / 2**GRID_BITS
    return snapped


def static_features(
    tt: torch.Tensor, o: torch.Tensor, d: torch.Tensor, r_rel: torch.Tensor
) -> torch.Tensor:
    """(B, n, 4Z + 1): travel times from and to all zones of origin and destination, and the
    request time relative to the taxi's free time, all in units of TIME_SCALE_S."""
    return torch.cat([tt[o], tt.T[o], tt[d], tt.T[d], r_rel.unsqueeze(-1)], dim=-1) / TIME_SCALE_S


def taxi_features(tt: torch.Tensor, start: torch.Tensor) -> torch.Tensor:
    """(B, 2Z): travel times from and to all zones of the taxi's start, scaled."""
    return torch.cat([tt[start], tt.T[start]], dim=-1) / TIME_SCALE_S


class PointerNet(nn.Module):
    """Scores the next passenger; `rollout` decodes whole orders (greedy or sampled)."""

    def __init__(self, n_zones: int, hidden: int = 64) -> None:
        super().__init__()
        self.n_zones, self.hidden = n_zones, hidden
        self.embed_p = nn.Linear(4 * n_zones + 1, hidden)
        self.embed_t = nn.Linear(2 * n_zones, hidden)
        self.cell = nn.GRUCell(hidden, hidden)
        self.w_s = nn.Linear(hidden, hidden, bias=False)
        self.w_d = nn.Linear(N_DYNAMIC, hidden, bias=False)
        self.w_h = nn.Linear(hidden, hidden)
        self.v = nn.Linear(hidden, 1, bias=False)
        self.double()

    def init_weights(self, rng: np.random.Generator) -> None:
        """Every weight uniform in +-1/sqrt(fan in) (torch's default bounds), drawn from `rng`
        in a fixed order and snapped to the grid."""
        with torch.no_grad():
            for module in self.modules():
                if isinstance(module, nn.Linear):
                    bound = module.in_features**-0.5
                elif isinstance(module, nn.GRUCell):
                    bound = module.hidden_size**-0.5
                else:
                    continue
                for p in module.parameters(recurse=False):
                    p.copy_(torch.from_numpy(rng.uniform(-bound, bound, tuple(p.shape))))
        self.snap_weights()

    def snap_weights(self) -> None:
        """Round every weight to the grid (differences below it between CPUs vanish)."""
        with torch.no_grad():
            for p in self.parameters():
                p.copy_(snap(p))

    def rollout(
        self,
        tt: torch.Tensor,
        start: torch.Tensor,
        o: torch.Tensor,
        d: torch.Tensor,
        r_rel: torch.Tensor,
        *,
        greedy: bool,
        uniforms: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Decode B instances of n passengers (taxi free at time 0, requests at r_rel seconds);
        float64 inputs. A sampled decode (not `greedy`) picks at step k the passenger where the
        cumulative probability first exceeds `uniforms[:, k]` ((B, n) in [0, 1)).

        Returns (orders (B, n) long, sum of log-probabilities (B,), total wait in s (B,)).
        """
        if not greedy and uniforms is None:
            raise ValueError("a sampled rollout needs uniforms")
        b, n = o.shape
        ar = torch.arange(b)
        e = self.embed_p(static_features(tt, o, d, r_rel))  # (B, n, H)
        es = self.w_s(e)
        h = torch.zeros(b, self.hidden, dtype=tt.dtype)
        x = self.embed_t(taxi_features(tt, start))
        t = torch.zeros(b, dtype=tt.dtype)
        zone = start.clone()
        serve = tt[o, d]
        mask = torch.zeros(b, n, dtype=torch.bool)
        logp = torch.zeros(b, dtype=tt.dtype)
        wait = torch.zeros(b, dtype=tt.dtype)
        orders = torch.empty(b, n, dtype=torch.long)
        for k in range(n):
            h = self.cell(x, h)
            travel = tt[zone.unsqueeze(1), o]  # (B, n)
            late = torch.relu(t.unsqueeze(1) + travel - r_rel)
            dyn = torch.stack([(r_rel - t.unsqueeze(1)), travel, late], dim=-1) / TIME_SCALE_S
            u = self.v(torch.tanh(es + self.w_d(dyn) + self.w_h(h).unsqueeze(1))).squeeze(-1)
            u = (u + (snap(u) - u).detach()).masked_fill(mask, float("-inf"))
            lp = torch.log_softmax(u, dim=-1)
            if greedy:
                j = u.argmax(dim=-1)
            else:
                assert uniforms is not None
                cdf = torch.cumsum(lp.detach().exp(), dim=-1)
                below = (cdf <= (uniforms[:, k] * cdf[:, -1]).unsqueeze(1)).sum(dim=-1)
                j = torch.where(below < n, below, u.argmax(dim=-1))
            logp = logp + lp[ar, j]
            orders[:, k] = j
            mask = mask.clone()
            mask[ar, j] = True
            dep = torch.maximum(t + travel[ar, j], r_rel[ar, j])
            wait = wait + dep - r_rel[ar, j]
            t = dep + serve[ar, j]
            zone = d[ar, j]
            x = e[ar, j]
        return orders, logp, wait
