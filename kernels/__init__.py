"""Sample kernels for progressive multi-frame rendering: AA offsets, lens discs, SSAO spirals."""

from .api import KINDS, KernelType, disc_kernel, square_kernel
from .concentric import concentric_disc
from .golden import r2_square, vogel_disc
from .grid import regular_grid
from .halton import halton, radical_inverse
from .ordering import ORDERS, KernelOrder, centre_first_indices, order_points
from .poisson import poisson_disc, poisson_radius, poisson_square
from .spiral import spiral_kernel
from .uniform import uniform_disc, uniform_square

__all__ = [
    "KINDS",
    "ORDERS",
    "KernelOrder",
    "KernelType",
    "centre_first_indices",
    "concentric_disc",
    "disc_kernel",
    "halton",
    "order_points",
    "poisson_disc",
    "poisson_radius",
    "poisson_square",
    "r2_square",
    "radical_inverse",
    "regular_grid",
    "spiral_kernel",
    "square_kernel",
    "uniform_disc",
    "uniform_square",
    "vogel_disc",
]
