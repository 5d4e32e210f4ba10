"""An exponential moving average of the networks' weights (layer 2, torch only; not in the paper).

Adam at the learning rates that train the tiny networks within minutes leaves the weights of
any one step noisy: on the corridor recipe, the held-out AbsRel of the raw DepthNet moved by up
to 0.03 between evaluations 200 steps apart (0.165, 0.150, 0.120, 0.125, 0.128 at steps 800 …
1600), that of the average with d = 0.99 by at most 0.007 (0.125, 0.123, 0.116, 0.117, 0.120).
The average ``θ̄ ← d·θ̄ + (1 − d)·θ`` after every step (Polyak averaging with an exponential
window of about 1/(1 − d) steps) is a smoother, usually better, model at no cost in steps.
BatchNorm's running statistics are averaged the same way; its step counters are copied.

The decay warms up as ``min(d, (1 + n) / (10 + n))`` after n updates, so that a short run's
average is not held back by the initial weights (the common convention, e.g. TensorFlow's
``ExponentialMovingAverage(num_updates=…)``).
"""
from __future__ import annotations

import copy

import torch


class WeightAverage:
    """Averaged copies of ``nets`` (a dict name → module, e.g. depth_net and pose_net).

    ``update(nets)`` after each optimiser step; ``nets`` are the averaged modules (eval mode,
    no gradients); ``state_dict()`` / ``load_state_dict()`` for checkpoints.
    """

    def __init__(self, nets: dict[str, torch.nn.Module], decay: float):
        if not (isinstance(decay, float) and 0.0 < decay < 1.0):
            raise ValueError(f"WeightAverage.decay: expected a float in (0, 1), got {decay!r}")
        self.decay, self.updates = decay, 0
        self.nets = {k: copy.deepcopy(m).eval().requires_grad_(False) for k, m in nets.items()}

    def current_decay(self) -> float:
        """The decay of the next update: ``min(decay, (1 + n) / (10 + n))`` after n updates."""
        return min(self.decay, (1 + self.updates) / (10 + self.updates))

    @torch.no_grad()
    def update(self, nets: dict[str, torch.nn.Module]) -> None:
        """Move every averaged parameter and float buffer towards ``nets``' current values
        (one fused lerp over all of them; BatchNorm's num_batches_tracked copied)."""
        if set(nets) != set(self.nets):
            raise ValueError(f"WeightAverage.update: expected networks {sorted(self.nets)}, got {sorted(nets)}")
        averaged, current, counters = [], [], []
        for name, net in nets.items():
            avg = self.nets[name]
            for a, b in [*zip(avg.parameters(), net.parameters()), *zip(avg.buffers(), net.buffers())]:
                if a.dtype.is_floating_point:
                    averaged.append(a)
                    current.append(b.detach())
                else:  # BatchNorm's num_batches_tracked
                    counters.append((a, b))
        torch._foreach_lerp_(averaged, current, 1.0 - self.current_decay())
        for a, b in counters:
            a.copy_(b)
        self.updates += 1

    def state_dict(self) -> dict:
        return {"decay": self.decay, "updates": self.updates,
                **{name: net.state_dict() for name, net in self.nets.items()}}

    def load_state_dict(self, state: dict) -> None:
        if state.get("decay") != self.decay:
            raise ValueError(f"WeightAverage.load_state_dict: decay {state.get('decay')!r} saved, "
                             f"{self.decay!r} requested")
        missing = sorted(set(self.nets) - set(state))
        if missing:
            raise ValueError(f"WeightAverage.load_state_dict: the saved state has no {missing}")
        for name, net in self.nets.items():
            net.load_state_dict(state[name])
        self.updates = int(state["updates"])
