"""sample student 'crashy': this module fails on import."""
import numpy as np

raise RuntimeError("half-finished: I will fix this tomorrow")
