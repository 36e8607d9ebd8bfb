"""Training speed of CNMP, CNEP (K = 2, 4, 8) and PEMP on the thesis' configurations.

For each configuration: iterations/s and samples/s of a full training step (sampling, forward,
backward, Adam, as ``fit`` runs it), and the achieved GFLOP/s of the matrix products the step
executes (recorded from one real step at the ATen level), as a fraction of this machine's dense
matmul peak measured in the same run.  A CNEP whose experts run in a Python loop (as in the
thesis author's code) is the reference for the batched experts.  One more row runs the CNEP-8
step with its forward, loss and backward compiled by ``torch.compile`` (inductor, C++ wrapper);
its compile time is printed and left out of its rate.  Why no row reaches half of the peak:
``benchmarks/step_overhead.py``.

    .venv/bin/python benchmarks/train_speed.py            # about 2 minutes on 2 cores
"""

from __future__ import annotations

import os
import time

import numpy as np
import torch
from step_overhead import _flops, _RecordMatmuls, interleaved
from torch import nn

from lfdbook.data import synthetic
from lfdbook.data.demonstrations import Demonstrations
from lfdbook.models.cnep import CNEP, batch_entropy, gate_weighted_nll, individual_entropy
from lfdbook.models.cnp import CNMP
from lfdbook.models.pemp import PEMP
from lfdbook.models.phases import step_index_scale
from lfdbook.training import ContextTargetSampler

ROUNDS, BURST = 25, 0.15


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


def executed_flops(model, batch) -> int:
    """Matmul FLOPs of one training step (forward + backward), recorded as torch executes them.

    Padded observation/target slots count: the step computes them (masks zero their effect).
    """
    rec = _RecordMatmuls()
    with rec:
        loss, _ = model.loss(batch)
        loss.backward()
    model.zero_grad(set_to_none=True)
    return sum(_flops(f, spec) for f, spec, _ in rec.calls)


def standard_extra_flops(model, batch: int, m_max: int) -> int:
    """What a batched CNEP's split first layer saves against the standard formulation.

    The standard (looped) experts multiply the latent ``r`` once per query, the batched ones
    once per trajectory; forward and the two backward products, for the "effective" column.
    """
    if not isinstance(model, CNEP) or isinstance(model, LoopedCNEP):
        return 0
    h = model.experts.weights[0].shape[2]
    return 3 * 2 * batch * (m_max - 1) * model.latent_dim * h * model.n_experts


def compiled_loss(model):
    """``batch -> CNEP loss``, the forward, loss and backward compiled by torch.compile.

    The same total as ``model.loss`` (Eq. 4.2) without the parts converted to floats, which
    would break the graph.  Shapes are fixed (padded to n_max, m_max), so it compiles once.
    For models without task parameters (the bimodal configuration).
    """
    if model.d_gamma:
        raise ValueError("compiled_loss handles models with d_gamma=0 only")
    w = model.loss_weights

    def total(obs_t, obs_y, obs_mask, query_t, query_y, query_mask):
        mean, std, gate = model(obs_t, obs_y, obs_mask, query_t)
        return (w.rec * gate_weighted_nll(mean, std, query_y, query_mask, gate)
                - w.batch * batch_entropy(gate) + w.ind * individual_entropy(gate))

    fn = torch.compile(total, options={"cpp_wrapper": True})
    return lambda b: (fn(b.obs_t, b.obs_y, b.obs_mask, b.query_t, b.query_y, b.query_mask),)


def prepare(model, demos, *, batch, n_max, m_max, compile_step: bool = False):
    """A training step as ``fit`` runs it, its executed and effective FLOPs, compile seconds."""
    sampler = ContextTargetSampler(demos, batch_size=batch, n_max=n_max, m_max=m_max)
    gen = torch.Generator().manual_seed(0)
    opt = torch.optim.Adam(model.parameters(), lr=3e-4, fused=True)  # as fit() does
    flops = executed_flops(model, sampler.sample(torch.Generator().manual_seed(1)))
    loss_of = model.loss
    compile_s = 0.0
    if compile_step:
        start = time.perf_counter()
        loss_of = compiled_loss(model)
        probe = sampler.sample(torch.Generator().manual_seed(2))
        got, want = loss_of(probe)[0], model.loss(probe)[0]
        got.backward()
        model.zero_grad(set_to_none=True)
        compile_s = time.perf_counter() - start
        if not torch.allclose(got, want, rtol=1e-5, atol=1e-5):
            raise RuntimeError(f"compiled loss {float(got)} differs from {float(want)}")

    def step():
        loss = loss_of(sampler.sample(gen))[0]
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    return step, flops, flops + standard_extra_flops(model, batch, m_max), compile_s


def main() -> None:
    threads = torch.get_num_threads()
    print(f"torch {torch.__version__}, {threads} threads; load average "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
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
    configs.append(("CNEP-8 compiled", lambda: CNEP(d_y=1, n_experts=8, **small), bimodal,
                    dict(bi, compile_step=True)))
    configs.append(("PEMP   simple ", lambda: PEMP(d_y=1, d_gamma=1, encoder_widths=(256,),
                                                  latent_dim=256, decoder_widths=(256,),
                                                  pe_scale=step_index_scale(1200)),
                    simple, dict(batch=20, n_max=100, m_max=100)))

    n = 1024
    a, b = torch.randn(n, n), torch.randn(n, n)
    steps, info, compile_s = {"peak": lambda: a @ b}, {}, 0.0
    for name, make, data, cfg in configs:
        torch.manual_seed(0)
        model = make()
        step, flops, effective, c = prepare(model, data, **cfg)
        compile_s += c
        steps[name] = step
        info[name] = (sum(p.numel() for p in model.parameters()), cfg["batch"], flops, effective)
    # Interleaved bursts, best per row: load from other processes hits every row alike, and
    # the peak is measured the same way in the same run.
    best = interleaved(steps, rounds=ROUNDS, burst=BURST)
    peak = 2 * n**3 / best.pop("peak") / 1e9
    print(f"dense {n}x{n} float32 matmul peak {peak:.0f} GFLOP/s; best of {ROUNDS} interleaved "
          f"bursts of {BURST} s per row; load average at the end {os.getloadavg()[0]:.2f}")
    rows, rates = [], {}
    for name, sec in best.items():
        params, batch, flops, effective = info[name]
        its = 1 / sec
        rates[name.strip()] = its
        rows.append((name, params, its, its * batch, its * flops / 1e9, its * effective / 1e9))
    print(f"{'configuration':18s} {'params':>8s} {'it/s':>8s} {'samples/s':>10s} "
          f"{'GFLOP/s':>8s} {'of peak':>8s} {'effective':>10s}")
    for name, params, its, samples, gflops, effective in rows:
        print(f"{name:18s} {params:8d} {its:8.1f} {samples:10.0f} {gflops:8.1f} "
              f"{gflops / peak:8.1%} {effective / peak:10.1%}")
    print("GFLOP/s counts the matrix products each step executes; 'effective' counts, for the\n"
          "batched CNEP, the products of the standard formulation it replaces (r multiplied once\n"
          "per query instead of once per trajectory), as a fraction of the same peak.")
    graphs = torch._dynamo.utils.counters["stats"]["unique_graphs"]
    print(f"CNEP-8 compiled: {compile_s:.0f} s to compile (not in its rate), {graphs} graph "
          f"compiled for all its batches (1 = no recompilation)")
    for k in (2, 4, 8):
        ratio = rates[f"CNEP-{k} bimodal"] / rates[f"CNEP-{k} looped"]
        print(f"CNEP-{k}: batched experts {ratio:.2f}x the iterations/s of the Python loop")
    print(f"CNEP-8: compiled step {rates['CNEP-8 compiled'] / rates['CNEP-8 bimodal']:.2f}x the "
          "iterations/s of the eager step")
    print("check: batched CNEP no slower than the Python loop at every K:",
          all(rates[f"CNEP-{k} bimodal"] >= rates[f"CNEP-{k} looped"] for k in (2, 4, 8)))
    gfl8 = rows[[r[0].strip() for r in rows].index("CNEP-8 compiled")][4]
    print("check: CNEP-8 (compiled) reaches 50% of the matmul peak in executed FLOPs:",
          gfl8 >= 0.5 * peak)


if __name__ == "__main__":
    main()
