"""Where the time of one CNEP-8 bimodal training step goes, against the dense matmul peak.

Issue 9 asks the batched CNEP at K = 8 on the bimodal configuration (batch 32, n_max = m_max =
10, widths 128) to reach half of this machine's dense matmul peak.  This script measures, in one
run and interleaved (so that other load on the machine hits every line alike), the pieces a
training step cannot do without:

* the matrix products the step really executes: recorded from one real step (forward, backward)
  at the ATen level, then replayed on fresh tensors of the same shapes and strides.  This is the
  rate torch reaches on the step's own shapes, and so an upper bound for the whole step: it
  would hold only if sampling, the element-wise work, autograd and Adam were free;
* one element-wise pass over a tensor the size of the experts' hidden activations
  (B * M * K * H floats), a pass the forward and backward make several times;
* the sampler (and its argsort of random keys against a topk that picks the same indices),
  the fused Adam update, and a one-parameter training step (the per-step floor of the
  framework: autograd, the optimiser, the Python calls);
* the whole step as ``fit`` runs it, and the same step on a fixed batch.

    .venv/bin/python benchmarks/step_overhead.py          # about 40 s
"""

from __future__ import annotations

import os
import time

import numpy as np
import torch
from torch.utils._python_dispatch import TorchDispatchMode

from lfdbook.data import synthetic
from lfdbook.models.cnep import CNEP
from lfdbook.training import ContextTargetSampler

aten = torch.ops.aten
_MATMULS = {aten.mm.default: (0, 1), aten.addmm.default: (1, 2), aten.bmm.default: (0, 1),
            aten.baddbmm.default: (1, 2)}


class _RecordMatmuls(TorchDispatchMode):
    """Records every matmul's operator, argument shapes and strides; counts all ATen calls."""

    def __init__(self):
        super().__init__()
        self.calls: list[tuple] = []
        self.n_ops = 0

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        self.n_ops += 1
        if func in _MATMULS:
            spec = [(a.shape, a.stride()) if isinstance(a, torch.Tensor) else a for a in args]
            self.calls.append((func, spec, kwargs or {}))
        return func(*args, **(kwargs or {}))


def _flops(func, spec) -> int:
    i, j = _MATMULS[func]
    a, b = spec[i][0], spec[j][0]
    return 2 * int(np.prod(a)) * int(b[-1])


def _tensor(spec) -> torch.Tensor:
    shape, stride = spec
    t = torch.empty_strided(shape, stride)
    t.copy_(torch.randn(shape))
    return t


def interleaved(fns: dict, rounds: int = 7, burst: float = 0.25, fastest: bool = False) -> dict:
    """Time per call (s) of each function, measured in interleaved bursts.

    The best burst's mean by default; ``fastest=True`` gives the fastest single call instead,
    the statistic least hurt by other processes on a shared machine.
    """
    for f in fns.values():
        for _ in range(5):
            f()
    best = dict.fromkeys(fns, float("inf"))
    clock = time.perf_counter
    for _ in range(rounds):
        for name, f in fns.items():
            n, start = 0, clock()
            while clock() - start < burst:
                t0 = clock()
                f()
                best[name] = min(best[name], clock() - t0) if fastest else best[name]
                n += 1
            if not fastest:
                best[name] = min(best[name], (clock() - start) / n)
    return best


def main() -> None:
    torch.manual_seed(0)
    k, batch, n_max, m_max, width = 8, 32, 10, 10, 128
    demos = synthetic.bimodal_sinusoids(80, 200, rng=np.random.default_rng(0))
    sampler = ContextTargetSampler(demos, batch_size=batch, n_max=n_max, m_max=m_max)
    gen = torch.Generator().manual_seed(0)
    model = CNEP(d_y=1, n_experts=k, encoder_widths=(width,), latent_dim=width,
                 decoder_widths=(width,))
    opt = torch.optim.Adam(model.parameters(), lr=3e-4, fused=True)  # as fit() does
    fixed = sampler.sample(gen)

    def step(b=None):
        loss, _ = model.loss(sampler.sample(gen) if b is None else b)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    step()
    rec = _RecordMatmuls()
    with rec:
        step(fixed)
    flops = sum(_flops(f, s) for f, s, _ in rec.calls)
    replay = [(f, [_tensor(s) if isinstance(s, tuple) else s for s in spec], kw)
              for f, spec, kw in rec.calls]

    def matmuls():
        for f, args, kw in replay:
            f(*args, **kw)

    hidden = torch.randn(batch * m_max * k * width)
    p = torch.nn.Parameter(torch.zeros(1))
    opt1 = torch.optim.Adam([p], lr=1e-3, fused=True)

    def trivial_step():
        loss = (p * p).sum()
        opt1.zero_grad(set_to_none=True)
        loss.backward()
        opt1.step()

    n = 1024
    a, b = torch.randn(n, n), torch.randn(n, n)
    t = interleaved({
        "peak": lambda: a @ b,
        "step": step,
        "fixed": lambda: step(fixed),
        "matmuls": matmuls,
        "sampler": lambda: sampler.sample(gen),
        "argsort": lambda: torch.rand(batch, demos.n_steps, generator=gen).argsort(dim=1),
        "topk": lambda: torch.rand(batch, demos.n_steps, generator=gen).topk(
            n_max + m_max, dim=1, largest=False).indices,
        "adam": opt.step,
        "trivial": trivial_step,
        "pass": lambda: torch.relu(hidden),
    }, fastest=True)
    peak = 2 * n**3 / t["peak"] / 1e9
    threads = torch.get_num_threads()
    print(f"torch {torch.__version__}, {threads} threads; dense {n}x{n} matmul peak "
          f"{peak:.0f} GFLOP/s\nevery time below is the fastest single call of interleaved bursts "
          f"(load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores)")
    print(f"CNEP-{k} bimodal step: {rec.n_ops} ATen calls, {len(rec.calls)} matmuls executing "
          f"{flops / 1e6:.1f} MFLOP (forward + backward)")

    def row(label, sec, with_flops=False):
        rate = f"{flops / sec / 1e9:8.1f} {flops / sec / 1e9 / peak:8.1%}" if with_flops else ""
        print(f"{label:52s} {sec * 1e6:9.0f} {rate}")

    print(f"{'piece':52s} {'us':>9s} {'GFLOP/s':>8s} {'of peak':>8s}")
    row("training step as fit() runs it (sample+fwd+bwd+Adam)", t["step"], True)
    row("the same step on a fixed batch (no sampling)", t["fixed"], True)
    row("the step's matmuls alone, replayed (same shapes)", t["matmuls"], True)
    row("sampler.sample (one batch)", t["sampler"])
    row("  of which its random permutation (argsort of keys)", t["argsort"])
    row("  the same first n_max + m_max indices by topk", t["topk"])
    row("fused Adam update (all parameters)", t["adam"])
    row("one-parameter training step (framework floor)", t["trivial"])
    row(f"one relu pass over the hidden activations ({hidden.numel()} floats)", t["pass"])
    print("the step's matmuls one by one (fastest single call of each):")
    mm_sum = 0.0
    for i, (f, spec, _) in enumerate(rec.calls):
        shapes = " x ".join(str(tuple(s[0])) for s in spec[_MATMULS[f][0]:_MATMULS[f][1] + 1])
        t1 = interleaved({"mm": lambda f=f, args=replay[i][1], kw=replay[i][2]: f(*args, **kw)},
                         rounds=3, burst=0.1, fastest=True)["mm"]
        mm_sum += t1
        fl = _flops(f, spec)
        print(f"  {f.__name__.split('.')[0]:8s} {shapes:32s} {fl / 1e6:6.2f} MFLOP "
              f"{t1 * 1e6:7.1f} us {fl / t1 / 1e9:6.1f} GFLOP/s")
    # A lower bound for any step built from today's kernels: each matmul at its fastest, the
    # cheapest index draw, one fused Adam update; no element-wise work, loss or autograd.
    # (the replay's time where one call above was slowed down by other load)
    mm_best = min(mm_sum, t["matmuls"])
    bound = mm_best + t["topk"] + t["adam"]
    need = flops / (0.5 * peak * 1e9)
    print(f"matmuls at their fastest {mm_best * 1e6:.0f} us ({flops / mm_best / 1e9 / peak:.1%} "
          f"of peak); + topk indices + Adam = {bound * 1e6:.0f} us, at most "
          f"{flops / bound / 1e9 / peak:.1%} of peak")
    print(f"50% of peak needs a whole step in {need * 1e6:.0f} us ({1 / need:.0f} it/s)")
    print("check: the step's matmuls alone, replayed, reach under 50% of the peak:",
          flops / t["matmuls"] / 1e9 < 0.5 * peak)
    print("check: fastest matmuls + index draw + Adam already exceed the 50%-of-peak step:",
          bound > need)


if __name__ == "__main__":
    main()
