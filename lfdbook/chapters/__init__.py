"""One module per notebook: the experiments, tables and figures of that lesson.

``notebooks/NNx_<name>.py`` is backed by ``lfdbook/chapters/<name>.py`` (when it needs more than
the layers below).  Chapter modules import every layer below them, but not each other: what two
chapters share lives in :mod:`lfdbook.chapters.common`.
"""
