"""The classical movement-primitive baselines the learned models are compared with.

* :mod:`~lfdbook.baselines.promp` -- ProMP (plain and contextual).
* :mod:`~lfdbook.baselines.classical` -- GMM-GMR variants and the Table 4.1 baseline wrappers.
* :mod:`~lfdbook.baselines.stable_mp` -- a compact Stable Motion Primitives.
"""
