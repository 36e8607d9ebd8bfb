"""Training speed of CNMP, CNEP (K = 2, 4, 8) and PEMP on the thesis' configurations.

For each configuration: iterations/s and samples/s of a full training step (sampling, forward,
backward, Adam), and the achieved GFLOP/s of the matrix products the step executes, as a
fraction of this machine's dense matmul peak measured in the same run.  A CNEP whose experts run
in a Python loop (as in the thesis author's code) is the reference for the batched experts.

    .venv/bin/python benchmarks/train_speed.py            # about 2 minutes on 2 cores
"""

from __future__ import annotations

import time

import numpy as np
import torch
from torch import nn

from lfdbook import synthetic
from lfdbook.cnep import CNEP
from lfdbook.cnp import CNMP
from lfdbook.demos import Demonstrations
from lfdbook.pemp import PEMP, step_index_scale
from lfdbook.training import ContextTargetSampler


class LoopedCNEP(CNEP):
    """CNEP with the experts evaluated one after another in Python (the reference)."""

    def __init__(self, **kw):
        super().__init__(**kw)
        self.loop = nn.ModuleList(self.experts.expert(k) for k in range(self.n_experts))
        del self.experts

    def forward(self, obs_t, obs_y, obs_mask, query_t, obs_gamma=None, query_gamma=None):
        r = self.encode(obs_t, obs_y, obs_mask, obs_gamma)
        gate = torch.softmax(self.gate(r), dim=-1)
        x = self.query_input(r, query_t, query_gamma)
        raw = torch.stack([expert(x) for expert in self.loop], dim=1)
        mean, std = self.gaussian(raw)
        return mean, std, gate


def matmul_peak(n: int = 1024, repeats: int = 10) -> float:
    """Best dense float32 matmul rate (GFLOP/s) on the current thread count."""
    a, b = torch.randn(n, n), torch.randn(n, n)
    for _ in range(3):
        a @ b
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        a @ b
        best = min(best, time.perf_counter() - t)
    return 2 * n**3 / best / 1e9


def _linear_flops(rows: int, net: nn.Module) -> int:
    return sum(2 * rows * m.in_features * m.out_features
               for m in net.modules() if isinstance(m, nn.Linear))


def step_flops(model, batch: int, n_max: int, m_max: int, *, as_executed: bool = True) -> int:
    """Matmul FLOPs of one training step (forward x 3 for forward + backward).

    ``as_executed=False`` counts a batched CNEP as if its experts' first layer multiplied the
    latent ``r`` once per query, as the standard (looped) formulation does: the work the
    batched step replaces, for the "effective" column.
    """
    fwd = _linear_flops(batch * n_max, model.encoder)
    if isinstance(model, LoopedCNEP):
        fwd += sum(_linear_flops(batch * m_max, e) for e in model.loop)
        fwd += _linear_flops(batch, model.gate)
    elif isinstance(model, CNEP) and not as_executed:
        ws = model.experts.weights
        fwd += sum(2 * batch * m_max * model.n_experts * w.shape[1] * w.shape[2] for w in ws)
        fwd += _linear_flops(batch, model.gate)
    elif isinstance(model, CNEP):
        ws = model.experts.weights
        k, d_r = model.n_experts, model.latent_dim
        d_f, h = ws[0].shape[1] - d_r, ws[0].shape[2]
        fwd += 2 * batch * d_r * h * k + 2 * batch * m_max * d_f * h * k  # split first layer
        fwd += sum(2 * batch * m_max * k * w.shape[1] * w.shape[2] for w in ws[1:])
        fwd += _linear_flops(batch, model.gate)
    else:
        fwd += _linear_flops(batch * m_max, model.decoder)
    return 3 * fwd


def measure(model, demos, *, batch, n_max, m_max, seconds: float = 6.0, warmup: int = 20):
    sampler = ContextTargetSampler(demos, batch_size=batch, n_max=n_max, m_max=m_max)
    gen = torch.Generator().manual_seed(0)
    opt = torch.optim.Adam(model.parameters(), lr=3e-4, fused=True)  # as fit() does

    def step():
        loss, _ = model.loss(sampler.sample(gen))
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    for _ in range(warmup):
        step()
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        step()
        n += 1
    its = n / (time.perf_counter() - start)
    return (its, its * step_flops(model, batch, n_max, m_max) / 1e9,
            its * step_flops(model, batch, n_max, m_max, as_executed=False) / 1e9)


def main() -> None:
    threads = torch.get_num_threads()
    peak = matmul_peak()
    print(f"torch {torch.__version__}, {threads} threads; dense matmul peak {peak:.0f} GFLOP/s")
    bimodal = synthetic.bimodal_sinusoids(80, 200, rng=np.random.default_rng(0))
    rng = np.random.default_rng(0)
    cycles = rng.integers(1, 6, size=180)
    t = np.linspace(0, 1, 1200)
    phase = rng.uniform(0, 2 * np.pi, size=(180, 1))
    y = 0.98 * np.sin(2 * np.pi * cycles[:, None] * t + phase)
    simple = Demonstrations(y[:, :, None], t, context=cycles[:, None] / 5.0)

    # The author's sizes: "widths 128" built one hidden layer of 128 in the encoder and in each
    # expert (CNEP-2: 50,950 parameters, the thesis' "~51k"); PEMP "widths 256" likewise.
    small = dict(encoder_widths=(128,), latent_dim=128, decoder_widths=(128,))
    bi = dict(batch=32, n_max=10, m_max=10)
    configs = [("CNMP   bimodal", lambda: CNMP(d_y=1, encoder_widths=(128,), latent_dim=128,
                                              decoder_widths=(258,)), bimodal, bi)]
    for k in (2, 4, 8):
        configs.append((f"CNEP-{k} bimodal", lambda k=k: CNEP(d_y=1, n_experts=k, **small),
                        bimodal, bi))
        configs.append((f"CNEP-{k} looped ", lambda k=k: LoopedCNEP(d_y=1, n_experts=k, **small),
                        bimodal, bi))
    configs.append(("PEMP   simple ", lambda: PEMP(d_y=1, d_gamma=1, encoder_widths=(256,),
                                                  latent_dim=256, decoder_widths=(256,),
                                                  pe_scale=step_index_scale(1200)),
                    simple, dict(batch=20, n_max=100, m_max=100)))

    print(f"{'configuration':18s} {'params':>8s} {'it/s':>8s} {'samples/s':>10s} "
          f"{'GFLOP/s':>8s} {'of peak':>8s} {'effective':>10s}")
    rates = {}
    for name, make, data, cfg in configs:
        torch.manual_seed(0)
        model = make()
        its, gflops, effective = measure(model, data, **cfg)
        rates[name.strip()] = its
        params = sum(p.numel() for p in model.parameters())
        print(f"{name:18s} {params:8d} {its:8.1f} {its * cfg['batch']:10.0f} {gflops:8.1f} "
              f"{gflops / peak:8.1%} {effective / peak:10.1%}", flush=True)
    print("GFLOP/s counts the matrix products each step executes; 'effective' counts, for the\n"
          "batched CNEP, the products of the standard formulation it replaces (r multiplied once\n"
          "per query instead of once per trajectory), as a fraction of the same peak.")
    for k in (2, 4, 8):
        ratio = rates[f"CNEP-{k} bimodal"] / rates[f"CNEP-{k} looped"]
        print(f"CNEP-{k}: batched experts {ratio:.2f}x the iterations/s of the Python loop")


if __name__ == "__main__":
    main()
