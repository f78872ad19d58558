"""powdercloud: a particle model of low-density granular flow interacting with an ambient fluid.

Reimplements and extends Niiya, Awazu & Nishimori, Geosciences 10(2), 69 (2020).
"""

from .mobility import KERNELS, mobility_product
from .params import PhysicalParams, paper_sizes

__version__ = "0.1.0"

__all__ = ["KERNELS", "PhysicalParams", "mobility_product", "paper_sizes", "__version__"]
