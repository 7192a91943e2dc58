"""sample student 'crashy': this module fails on import."""

raise RuntimeError("half-finished: I will fix this tomorrow")
