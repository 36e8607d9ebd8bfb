"""The models of the book: the conditional core and the three primitives built on it.

* :mod:`~lfdbook.models.phases` -- what a network sees of time: linear, none, positional, both.
* :mod:`~lfdbook.models.cnp` -- the encoder, masked mean and query core; CNMP and the FFNN.
* :mod:`~lfdbook.models.cnep` -- CNEP: a gate and several experts (thesis Chapter 4).
* :mod:`~lfdbook.models.pemp` -- PEMP: CNMP with the positional encoding (thesis Chapter 5).
* :mod:`~lfdbook.models.registry` -- a model's ``config()`` back into the model.
* :mod:`~lfdbook.models.sizing` -- parameter counts and the widths that match a budget.

Models depend on torch and :mod:`lfdbook.validation` only; they know nothing of data sets,
training loops or chapters.
"""
