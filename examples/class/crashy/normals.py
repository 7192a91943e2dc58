"""sample student 'crashy': every function divides by zero."""


def triangle_normal(p0, p1, p2):
    return 1 / 0


def face_normals(vertices, faces):
    return 1 / 0
