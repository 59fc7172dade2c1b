"""Synthetic omnidirectional demo input: a robot touring a generated indoor plan.

Nothing is downloaded; everything follows from a seed.

Examples
--------
>>> from hct.synth import FloorPlan, Tour, Lighting, render_tour
>>> plan = FloorPlan.generate(seed=0)
>>> tour = Tour.mapping(plan, frames=300)
>>> frames = render_tour(plan, tour, size=(512, 384), lighting=Lighting.day(), seed=0)
>>> f = next(frames)
>>> f.image.shape, f.label
((384, 512, 3), 'corridor')
>>> frames.ring.center
(256.0, 192.0)
"""

from .floorplan import Door, FloorPlan, RoomStyle, Segment
from .lighting import Lighting
from .render import RenderedTour, Renderer, SynthFrame, render_tour
from .ring import RingGeometry, ring_geometry
from .sequence import cold_filename, write_sequence
from .tour import Tour

__all__ = [
    "FloorPlan",
    "Segment",
    "Door",
    "RoomStyle",
    "Tour",
    "Lighting",
    "RingGeometry",
    "ring_geometry",
    "Renderer",
    "RenderedTour",
    "SynthFrame",
    "render_tour",
    "write_sequence",
    "cold_filename",
]
