"""Object sets: what the Jaco's items are made of, chosen in the spec as `scene.objects`.

- "boxes" (the default): every item is its task template's box, as sized for the hand (the 4 cm
  office crate); nothing is drawn, so a scene is bit for bit what it was before object sets existed.
- "mixed": each of R's items is drawn, from the episode's own `objects` stream (so the layout,
  placement and perception streams draw what they drew before), as a box, an upright cylinder or a
  sphere with equal probability, sized from about 2.5 to 7 cm and weighing 20 to 400 g:
    box       the side the fingers close across 2.5–5 cm, the other 2.5–7 cm (the body's x axis,
              the longer), height 2.5–6 cm;
    cylinder  diameter 2.5–5 cm, height 2.5–7 cm;
    sphere    diameter 2.5–5 cm.
  The widest thing the Jaco's three fingers close across is about 5.5 cm (sim/grasp_planner.py), so
  no drawn item is wider than 5 cm across its narrowest horizontal side. Mass is log-uniform between
  what 0.3 and 8 g/cm³ (cork to steel) give the item's volume, within 20–400 g, so a 2.5 cm sphere is
  never 400 g. Friction stays the scene's `items.friction` times the randomization level's
  per-item friction factor (sim/randomization.py), so frictions are randomised per level as for
  boxes; the level's mass factor is not applied on top of the drawn mass.
- "mixed-tall": as "mixed" with a fourth class, equally likely, the tall box: 3–4.5 cm across both
  horizontal sides, 8–12 cm tall, 100–400 g (log-uniform). The planner takes those taller than
  9.6 cm from the side (sim/grasp_planner.py). Its draws come from the same objects stream, five
  per item, so "boxes" and "mixed" draw exactly what they drew before it existed.

The sizes above are the office's (OFFICE_SIZES). A scene with less room passes its own `Sizes`: the
kitchen's units are drawn within 2.5–4 cm (KITCHEN_SIZES, domains/kitchen/scene.py says why), from
the same five draws per item, so only the mapping of the draws to sizes differs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

OBJECT_SETS = ("boxes", "mixed", "mixed-tall")
CLASSES = ("box", "cylinder", "sphere")
TALL_CLASSES = (*CLASSES, "tall box")
# The episode's stream for object draws: a spawn key of its own, apart from sim/randomization's.
_STREAM_KEY = 0x0B1EC7
# Sizes (m): the narrow horizontal width, the other horizontal width, and the height of each class.
GRASP_WIDTH = (0.025, 0.05)
LONG_SIDE = 0.07
BOX_HEIGHT = (0.025, 0.06)
CYLINDER_HEIGHT = (0.025, 0.07)
MASS = (0.02, 0.4)  # kg
DENSITY = (300.0, 8000.0)  # kg/m³
TALL_WIDTH = (0.03, 0.045)
TALL_HEIGHT = (0.08, 0.12)
TALL_MASS = (0.1, 0.4)  # kg


@dataclass(frozen=True)
class Sizes:
    """The size ranges (m) of the mixed set's classes: the narrow horizontal width (a box's, a
    cylinder's and a sphere's diameter), a box's longest horizontal side, and the heights."""

    grasp_width: tuple[float, float]
    long_side: float
    box_height: tuple[float, float]
    cylinder_height: tuple[float, float]


OFFICE_SIZES = Sizes(GRASP_WIDTH, LONG_SIDE, BOX_HEIGHT, CYLINDER_HEIGHT)
# Every side 2.5–4 cm: a unit fits a kitchen bin's row and the pot's slots (domains/kitchen/scene.py).
KITCHEN_SIZES = Sizes((0.025, 0.04), 0.04, (0.025, 0.04), (0.025, 0.04))


@dataclass(frozen=True)
class ObjectDraw:
    """One drawn item: its shape, its MuJoCo geom size (box half extents; cylinder radius and half
    height; sphere radius) and its mass (kg); `label` names a class other than its shape ("tall
    box"), recorded only then."""

    shape: str
    size: tuple[float, ...]
    mass: float
    label: str | None = None

    @property
    def volume(self) -> float:
        return volume(self.shape, self.size)

    def as_dict(self) -> dict:
        named = {} if self.label is None else {"class": self.label}
        return {"shape": self.shape, "size": list(self.size), "mass": self.mass, **named}


def volume(shape: str, size) -> float:
    """Volume (m³) of a MuJoCo box, cylinder or sphere of geom size `size`."""
    if shape == "box":
        return 8.0 * size[0] * size[1] * size[2]
    if shape == "cylinder":
        return np.pi * size[0] ** 2 * 2.0 * size[1]
    return 4.0 / 3.0 * np.pi * size[0] ** 3


def objects_stream(seed: int) -> np.random.Generator:
    """The episode's generator for the mixed set's draws."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(_STREAM_KEY,)))


def draw_object(rng: np.random.Generator, classes: tuple[str, ...] = CLASSES,
                sizes: Sizes = OFFICE_SIZES) -> ObjectDraw:
    """One item of the mixed set, or with `classes` TALL_CLASSES of the mixed-tall set (see the
    module docstring), sized within `sizes`. Five draws whatever the class, so one item's class
    never shifts the next item's draws."""
    pick, a, b, c, m = rng.random(5)
    low_width, high_width = sizes.grasp_width
    width = low_width + a * (high_width - low_width)
    shape = classes[int(pick * len(classes))]
    if shape == "tall box":
        across = [float(TALL_WIDTH[0] + u * (TALL_WIDTH[1] - TALL_WIDTH[0])) for u in (a, b)]
        height = float(TALL_HEIGHT[0] + c * (TALL_HEIGHT[1] - TALL_HEIGHT[0]))
        mass = float(np.exp(np.log(TALL_MASS[0]) + m * (np.log(TALL_MASS[1]) - np.log(TALL_MASS[0]))))
        return ObjectDraw("box", (max(across) / 2, min(across) / 2, height / 2), mass, "tall box")
    if shape == "box":
        long_side = width + b * (sizes.long_side - width)
        height = sizes.box_height[0] + c * (sizes.box_height[1] - sizes.box_height[0])
        size: tuple[float, ...] = (long_side / 2, width / 2, height / 2)
    elif shape == "cylinder":
        height = sizes.cylinder_height[0] + c * (sizes.cylinder_height[1] - sizes.cylinder_height[0])
        size = (width / 2, height / 2)
    else:
        size = (width / 2,)
    v = volume(shape, size)
    low, high = max(MASS[0], DENSITY[0] * v), min(MASS[1], DENSITY[1] * v)
    mass = float(np.exp(np.log(low) + m * (np.log(high) - np.log(low)))) if high > low else low
    return ObjectDraw(shape, tuple(float(s) for s in size), mass)


def draw_objects(seed: int, names: list[str], object_set: str = "mixed",
                 sizes: Sizes = OFFICE_SIZES) -> dict[str, ObjectDraw]:
    """One draw of `object_set` ("mixed" or "mixed-tall") per item name, in the given order, from the
    seed's objects stream, sized within `sizes`."""
    rng = objects_stream(seed)
    classes = TALL_CLASSES if object_set == "mixed-tall" else CLASSES
    return {name: draw_object(rng, classes, sizes) for name in names}
