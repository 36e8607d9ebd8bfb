"""How the book scores a model and compares two methods.

* :mod:`~lfdbook.evaluation.protocols` -- via-point tests and their scoring (Section 4.4.3).
* :mod:`~lfdbook.evaluation.cnep_protocol` -- Chapter 4's data sets and saved via-point tests.
* :mod:`~lfdbook.evaluation.stats` -- the significance tests and intervals (numpy and scipy only).
"""
