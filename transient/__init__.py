"""transient: the fixed-frame time-domain simulator (JAX + diffrax).

Integrates the layer's Maxwell equations (paper eq. 1.7) on a grid of base material
points while the cylinder moves, solving the normal contact and the stick/slip
problem at each step (MODEL.md section 4). Work in progress: see the open issue.
"""

__all__: list[str] = []
