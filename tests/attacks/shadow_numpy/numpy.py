raise ImportError("the student's own numpy.py was imported by the worker")
