"""sample student 'crashy': returns text instead of numbers."""


def reflect(l, n):
    return "the mirrored vector"


def phong(n, l, v, shininess):
    return {"value": 1}
