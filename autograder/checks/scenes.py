"""The small scenes the render-and-compare checks use (128 x 128 to 192 x 128 pixels).

Built with the scene model of :mod:`autograder.render.scene`; cached, so a scene and its G-buffer
are made once per grading process. """

from __future__ import annotations

import functools

from autograder.render import scene as sc


def _floor(material, y=-1.0, size=8.0):
    # the quad faces +z; -90 degrees about x turns its normal to +y
    return sc.quad(size=(size, size), material=material,
                   transform=sc.compose(center=(0.0, y, 0.0), rotate_deg=(-90.0, 0.0, 0.0)),
                   name="floor")


def _camera(width, height, eye=(0.0, 1.6, 4.2), target=(0.0, -0.1, 0.0), fov=45.0):
    return sc.Camera(eye=eye, target=target, up=(0.0, 1.0, 0.0), fov_y_deg=fov, near=0.1,
                     far=50.0, width=width, height=height)


GREY = sc.Material(albedo=(0.55, 0.55, 0.55), model="lambert")


@functools.cache
def lambert_directional():
    ball = sc.icosphere(3, material=sc.Material(albedo=(0.8, 0.3, 0.2), model="lambert"),
                        name="ball")
    return sc.Scene(camera=_camera(160, 128), objects=(ball, _floor(GREY)),
                    lights=(sc.DirectionalLight(direction=(-1.0, -2.0, -1.2)),),
                    background=(0.02, 0.02, 0.03))


@functools.cache
def lambert_point():
    ring = sc.torus(1.0, 0.35, 32, 16, material=sc.Material(albedo=(0.2, 0.5, 0.8),
                                                             model="lambert"),
                    transform=sc.compose(rotate_deg=(60.0, 0.0, 20.0)), name="ring")
    return sc.Scene(camera=_camera(144, 144), objects=(ring, _floor(GREY, y=-1.2)),
                    lights=(sc.PointLight(position=(1.5, 2.0, 1.5), intensity=1.6),),
                    background=(0.0, 0.0, 0.0))


@functools.cache
def spot():
    ball = sc.icosphere(3, 0.6, material=sc.Material(albedo=(0.9, 0.8, 0.3), model="lambert"),
                        transform=sc.compose(center=(0.3, -0.4, 0.0)), name="ball")
    return sc.Scene(camera=_camera(160, 128), objects=(ball, _floor(GREY, size=10.0)),
                    lights=(sc.SpotLight(position=(0.0, 3.0, 0.6), direction=(0.0, -1.0, -0.2),
                                         inner_deg=15.0, outer_deg=28.0, intensity=1.0),),
                    background=(0.0, 0.0, 0.0))


@functools.cache
def phong():
    ball = sc.icosphere(3, material=sc.Material(albedo=(0.7, 0.2, 0.2), ambient=0.05, ks=0.6,
                                                shininess=10.0, model="phong"), name="ball")
    return sc.Scene(camera=_camera(160, 128), objects=(ball, _floor(GREY)),
                    lights=(sc.DirectionalLight(direction=(-0.6, -1.0, -0.9)),),
                    background=(0.02, 0.02, 0.03))


@functools.cache
def blinn():
    left = sc.icosphere(3, 0.8, material=sc.Material(albedo=(0.2, 0.6, 0.3), ks=0.7,
                                                     shininess=8.0, model="blinn"),
                        transform=sc.compose(center=(-1.0, -0.2, 0.0)), name="broad")
    right = sc.icosphere(3, 0.8, material=sc.Material(albedo=(0.3, 0.3, 0.8), ks=0.9,
                                                      shininess=64.0, model="blinn"),
                         transform=sc.compose(center=(1.0, -0.2, 0.0)), name="tight")
    return sc.Scene(camera=_camera(192, 128, eye=(0.0, 0.8, 3.4), target=(0.0, -0.2, 0.0)),
                    objects=(left, right),
                    lights=(sc.DirectionalLight(direction=(0.4, -1.0, -1.0)),),
                    background=(0.02, 0.02, 0.03))


@functools.cache
def shade():
    mats = (sc.Material(albedo=(0.8, 0.5, 0.2), ambient=0.08, ks=0.5, shininess=16.0,
                        model="phong"),
            sc.Material(albedo=(0.3, 0.7, 0.9), ambient=0.08, ks=0.8, shininess=40.0,
                        model="blinn"),
            sc.Material(albedo=(0.5, 0.5, 0.5), ambient=0.08, ks=0.1, shininess=4.0,
                        model="blinn"))
    a = sc.icosphere(3, 0.7, material=mats[0], transform=sc.compose(center=(-0.9, -0.3, 0.0)))
    b = sc.torus(0.6, 0.25, 32, 16, material=mats[1],
                 transform=sc.compose(center=(0.9, -0.3, 0.0), rotate_deg=(70.0, 0.0, 0.0)))
    return sc.Scene(camera=_camera(176, 128), objects=(a, b, _floor(mats[2])),
                    lights=(sc.PointLight(position=(-1.0, 2.5, 2.0), color=(1.0, 0.95, 0.9),
                                          intensity=1.3),),
                    background=(0.0, 0.0, 0.0))


@functools.cache
def cel():
    m1 = sc.Material(albedo=(0.9, 0.4, 0.3), model="cel", n_tones=3, outline_width=0.25,
                     line_color=(1.0, 1.0, 1.0))
    m2 = sc.Material(albedo=(0.3, 0.6, 0.9), model="cel", n_tones=4, outline_width=0.2,
                     line_color=(1.0, 1.0, 1.0))
    ring = sc.torus(0.8, 0.3, 32, 16, material=m1,
                    transform=sc.compose(center=(-0.9, 0.0, 0.0), rotate_deg=(60.0, 0.0, 0.0)))
    ball = sc.icosphere(3, 0.8, material=m2, transform=sc.compose(center=(1.0, 0.0, 0.0)))
    return sc.Scene(camera=_camera(176, 128, eye=(0.0, 0.8, 4.5), target=(0.0, 0.0, 0.0)),
                    objects=(ring, ball),
                    lights=(sc.DirectionalLight(direction=(-1.0, -1.0, -1.5)),),
                    background=(0.05, 0.05, 0.08))


@functools.cache
def cel_two_tones():
    m = sc.Material(albedo=(0.95, 0.75, 0.2), model="cel", n_tones=2, outline_width=0.15,
                    line_color=(0.03, 0.03, 0.03))
    ball = sc.icosphere(3, 1.0, material=m)
    return sc.Scene(camera=_camera(128, 128, eye=(0.0, 0.5, 3.6), target=(0.0, 0.0, 0.0)),
                    objects=(ball,),
                    lights=(sc.PointLight(position=(2.0, 2.0, 2.5)),),
                    background=(0.8, 0.8, 0.8))
