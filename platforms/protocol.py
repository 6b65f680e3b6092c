"""The kernel protocol every platform module implements, and the codes it shares.

All arrays are C-contiguous float64; positions have shape ``(n, 3)`` and are
already shifted so that the wall (if any) is the plane z = 0.  ``model`` is one
of :data:`KERNEL_MODELS` (the far-field models that kernels evaluate; the
lubricated models are built on them in :mod:`openmm_hshake.hydro`).  ``a`` is the bead radius and ``eta`` the viscosity, both
bare floats in one consistent unit system.  Kernels do no input validation:
the public classes in :mod:`openmm_hshake.hydro` do it once.

Mobility kernels
----------------
``mobility_matrix(x, a, eta, model, rotation) -> ndarray``
    Dense ``(3n, 3n)`` torque-free translational mobility (the UF block), or
    with ``rotation=True`` the ``(6n, 6n)`` grand mobility
    ``[[UF, UT], [WF, WT]]``, each block particle-major.
``mobility_apply(x, a, eta, model, forces, torques) -> (U, W)``
    Matrix-free product.  ``torques`` may be ``None``: then ``U = UF·F`` and
    ``W`` is ``None``.  ``U`` and ``W`` have shape ``(n, 3)``.
``mobility_pair_blocks(x, a, eta, model, i, j) -> ndarray``
    The 3×3 UF blocks μ_ij for the index arrays ``i`` and ``j`` (shape
    ``(m, 3, 3)``); ``i == j`` gives self blocks.

Constraint kernels
------------------
``kinds`` (l,) int64 (0 distance, 1 angle, 2 torsion), ``indices`` (l, 4)
int64 padded with -1, ``targets`` (l,) float64 (d in nm, angles in rad).

``constraint_values(x, kinds, indices, targets) -> (l,)``
    σ_k of Kutteh (2004), Eqs. 40, 43, 46.
``constraint_gradients(x, kinds, indices, targets) -> (l, 4, 3)``
    ∇σ_k for each particle slot (Wilson vectors); NaN rows where singular.
``constraint_singularities(x, kinds, indices, targets) -> (l,)``
    :data:`REGULAR` (0) where regular, else one of the singularity codes below.
``stage_one_sweep(x, kinds, indices, targets, g, tol, gamma) -> int``
    HSHAKE stage I (Eqs. 26, 29) in place on ``x``: the number of
    constraints found out of tolerance, or −(k+1) if constraint k is
    singular.

Optional kernels
----------------
``hshake_dense_iterations(x, kinds, indices, targets, g, tol, g_far, constrained,
max_iterations, weight, bound, total) -> (nit, status, k)``
    The whole HSHAKE iteration with a dense stage II (``x[constrained] +=
    g_far @ γ``) in one compiled loop.  Without it, the ``hshake`` solver
    (:mod:`openmm_hshake.constraints.solvers.hshake`) runs the same iteration
    in Python, calling ``stage_one_sweep``.

Shared codes
------------
Every platform takes these from here, never from another platform.  They are
array contents passed to and returned by kernels, not serialised.

To add a platform, see ``docs/extending.md``: a package under ``platforms/``
exporting the kernels above and ``PLATFORM_NAME``, one entry in the registry
of ``platforms/__init__.py``, and the conformance tests
(``tests/unit/test_platform_conformance.py``) run it against ``reference``.
"""

#: The far-field models the mobility kernels evaluate, with the integer codes
#: compiled kernels switch on.
KERNEL_MODELS = {"free_draining": 0, "rpy": 1, "rpy_wall": 2}
MODELS = tuple(KERNEL_MODELS)

#: Constraint kinds (``kinds`` array).
DISTANCE, ANGLE, TORSION = 0, 1, 2

#: Singularity codes of ``constraint_singularities``.
REGULAR = 0
COINCIDENT = 1  # coincident beads / zero-length bond
COLLINEAR_ANGLE = 2  # angle at (near) 0 or pi
COLLINEAR_TORSION_B = 3  # torsion's bond angle a-b-c at (near) 0 or pi
COLLINEAR_TORSION_C = 4  # torsion's bond angle b-c-d at (near) 0 or pi
NONFINITE = 5  # a coordinate of the constraint's beads is NaN or inf

#: sin of an angle below this is "collinear".
SINGULAR_SIN = 1e-6
#: Relative bond length below this is "coincident".
SINGULAR_LENGTH = 1e-6

REQUIRED = ("mobility_matrix", "mobility_apply", "mobility_pair_blocks", "constraint_values",
            "constraint_gradients", "constraint_singularities", "stage_one_sweep")


def check_platform(module):
    """Raise AttributeError if ``module`` lacks a kernel of the protocol."""
    missing = [name for name in REQUIRED if not hasattr(module, name)]
    if missing:
        raise AttributeError(f"platform {module.__name__} lacks kernels {missing}")
    return module
