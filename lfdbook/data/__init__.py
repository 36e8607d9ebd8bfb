"""Demonstrations: the container every model trains on and the data sets of the chapters.

* :mod:`~lfdbook.data.demonstrations` -- :class:`~lfdbook.data.demonstrations.Demonstrations`
  and the per-dimension normaliser.
* :mod:`~lfdbook.data.toy_data` -- the tour's seeded 1-D generators.
* :mod:`~lfdbook.data.synthetic` -- the thesis' synthetic sets (Sections 4.4.1-4.4.3).
* :mod:`~lfdbook.data.periodic` -- the periodic sets and conditioning test of Table 5.1.
* :mod:`~lfdbook.data.ur10_real` -- the real UR10's bottle-opening recordings (Section 5.3.3),
  their turning phases and turn counts.
"""
