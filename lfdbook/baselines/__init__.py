"""The classical movement-primitive baselines the learned models are compared with.

* :mod:`~lfdbook.baselines.promp` -- ProMP, plain (Table 4.1) and contextual (Table 5.1), and the
  one basis-count sweep.
* :mod:`~lfdbook.baselines.gmm_gmr` -- the GMM-GMR variants of Table 4.1 (trajectory GMM,
  time-input GMR) and their component-count sweep.
* :mod:`~lfdbook.baselines.base` -- what the via-point baselines share: argument checks and the
  choice of a size on validation tests.
* :mod:`~lfdbook.baselines.stable_mp` -- a compact Stable Motion Primitives.
"""
