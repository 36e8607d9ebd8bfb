"""The book machinery: the notebook harness, the thesis' targets and the reproduction report."""
