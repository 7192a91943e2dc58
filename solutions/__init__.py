"""Reference implementations of the lighting chapter, one module per section.

Each function body carries ``### BEGIN SOLUTION`` / ``### END SOLUTION`` markers; the student
stubs in ``chapters/`` are generated from these files by ``lightlab stubs``. Modules import their
siblings relatively (``from .diffuse import normalize``); generation turns that into the flat
``from diffuse import normalize`` of a student's folder.
"""
