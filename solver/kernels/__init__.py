"""Warp functions and kernels only, grouped by physics; the solver's classes launch them."""

#: The modules that define kernels (arithmetic, boundaries and loads hold functions only, compiled into
#: the kernels that call them): where Warp's module options apply and what compiles ahead of time.
KERNEL_MODULES = ("solver.kernels.sph", "solver.kernels.neighbours", "solver.kernels.bodies",
                  "solver.kernels.lubrication", "solver.kernels.driving", "solver.kernels.volume",
                  "solver.kernels.reduction")
