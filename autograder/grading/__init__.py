"""Grading: take submissions in, run the checks through the sandbox, judge, score, report."""
