"""The seed paper's 5-DOF constant-surge AUV model, Eq. (1)-(6), and its term registry.

State (SI, body axes x forward, y starboard, z down; Euler angles ZYX)::

    index  0  1  2  3  4  5  6  7  8    9      10   11  12  13
    name   v  w  p  q  r  x  y  z  phi  theta  psi  dr  ds  db

u is constant (the paper's assumption: surge is not simulated). dr, ds, db are
the actual rudder, stern-plane and bow-plane deflections: actuator states
integrated inside the ODE (see :func:`servo_rate`).

Eq. (1), mass matrix times accelerations = forces, with the paper's typos resolved
(each choice is also written where it is used)::

    [ m-Y_vdot     0      -Y_pdot       0         -Y_rdot  ] [v_dot]   [f1]
    [   0       m-Z_wdot     0        -Z_qdot        0     ] [w_dot]   [f2]
    [ -K_vdot      0      Ix-K_pdot     0            0     ] [p_dot] = [f3]
    [   0       -M_wdot      0       Iy-M_qdot       0     ] [q_dot]   [f4]
    [ -N_vdot      0         0          0        Iz-N_rdot ] [r_dot]   [f5]

* row 2: the paper prints ``-Z_pdot`` in the q_dot column; it is ``-Z_qdot``.
* row 3: the paper has plain ``I_x``; ``K_pdot`` (roll added inertia) is a named
  extension, 0 reproduces the paper exactly.
* row 5: the paper prints ``I_y - N_rdot``; it is ``I_z - N_rdot``.

Eq. (2)-(6), the right-hand sides f1..f5, are the sum of the hydrodynamic terms of
:data:`TERMS` (coefficient x regressor) plus the known rigid-body and restoring
terms of :func:`rigid_body_restoring`:

* Eq. (2) f1 = Y_rr r|r| + Y_r u r + Y_wp w p + Y_dr u^2 dr + Y_vr sign(v) V |r|
  + Y_v u v + Y_vv v V  - m u r + m w p                      (V = sqrt(v^2 + w^2))
* Eq. (3) f2 = Z_q u q + Z_uu u^2 + Z_w u w + Z_ww w V + Z_vv v^2 + Z_ds u^2 ds
  + Z_db u^2 db + m u q - m v p.  The paper's Eq. (3) writes ``Z_ds u ds`` but its
  Eq. (9) ``u^2 ds``; every control term is u^2 delta, so u^2 ds is used.
* Eq. (4) f3 = K_r u r + K_v u v [+ K_p u p + K_pp p|p|] - m g h cos(theta) sin(phi)
  - (Iz - Iy) q r.  The paper has no roll damping (roll is then undamped); ``K_p``
  (regressor u p) and ``K_pp`` (p|p|, REMUS's published form) are named extensions.
* Eq. (5) f4 = M_q u q + M_wq V q + M_uu u^2 + M_w u w + M_vv v^2 + M_ds u^2 ds
  + M_db u^2 db [+ M_qq q|q|] - m g h sin(theta) - (Ix - Iz) r p.  (the paper's
  ``|w^2+v^2| q`` regressor is read as V q, the seed's M_|w|q; M_qq, REMUS's published
  quadratic pitch damping, is a named extension)
* Eq. (6) f5 = N_rr r|r| + N_r u r + N_vr V r + N_v u v + N_dr u^2 dr - (Iy - Ix) p q.

Optional constant terms (:data:`CONSTANT_TERMS`, 0 in the bundled vehicles, so 0 reproduces
the paper): Y_0 u^2, K_0 u^2, N_0 u^2 beside Z_uu u^2 and M_uu u^2, one constant force or
moment per equation (trim, propeller torque in roll) scaled with the dynamic pressure.

Terms real torpedo AUVs need beyond the seed model (:data:`EXTRA_TERMS`, 0 in the bundled
vehicles unless their file gives them, identified only when a session asks; their regressors
are :func:`extra_regressors`, computed only when one of them is non-zero, so the seed model's
sums are unchanged bit for bit):

* propeller roll torque ``K_nn`` n|n| and ``K_un`` u|n| (n the propeller speed in rev/s from
  an ``rpm`` channel; Q = rho D^5 K_Q(J) n|n| with K_Q linear in the advance ratio J);
* hydrostatic biases ``Z_B``, ``M_B``: a constant heave force and pitch moment of the body
  (net buoyancy W - B and its lever), g L cos(theta) cos(phi) in the prime system
  (force = 0.5 rho L^2 Z_B g L cos(theta) cos(phi));
* speed-independent linear damping ``Y_v0`` c v, ``Y_r0`` c r, ``Z_w0``, ``Z_q0``, ``K_p0``,
  ``M_w0``, ``M_q0``, ``N_v0``, ``N_r0``, ``X_u0`` with c = sqrt(g L): beside the seed's
  u-proportional ``Y_v`` u v ..., the damping derivative of a real hull is Y_v u + Y_v0 c, so
  its prime value changes with the speed;
* cross-flow drag ``M_ww`` w V and ``N_vv`` v V (Prestero's M_w|w|, N_v|v|, V = sqrt(v^2 +
  w^2)): the quadratic moments of the hull's cross-flow drag, which the seed (a symmetric
  NPS AUV II) lacks; with them the strip integral of a torpedo hull's cross-flow drag in a
  steady turn (the pivot point on the hull) is fitted to 0.3 % instead of 5 %;
* strip cross-flow drag ``Y_cf``, ``N_cf`` (horizontal plane) and ``Z_cf``, ``M_cf`` (vertical):
  the hull's cross-flow drag summed over its stations by strip theory, each station x moving
  sideways at v + x r (down at w - x q): int |s| s dx / L and int x |s| s dx / L^2 over the
  stations -e L/2 .. e L/2 (:func:`strip_integrals`, closed form; e the vehicle's
  ``cross_flow_extent``, the kernels' ``phys[10]`` = e L, ``length`` 1 in the prime system);
* the surge equation (``model: 6dof``, Eq. X): ``X_uu`` u|u|, ``X_vv`` v^2, ``X_ww`` w^2,
  ``X_rr`` r^2, ``X_qq`` q^2, ``X_vr`` v r, ``X_wq`` w q, fin drag ``X_drdr`` u^2 dr^2,
  ``X_dsds`` u^2 ds^2, ``X_dbdb`` u^2 db^2, thrust ``X_nn`` n|n| + ``X_un`` u|n| from the rpm
  channel or a constant thrust ``X_T`` (g L), and the added mass ``X_udot``. With it the
  state gains u (index 11 of the 6-DOF replay) and Eq. (1) becomes 6x6 (rows and columns
  Y, Z, K, M, N, X: the seed's 5x5 block first), with Fossen's m z_G coupling of surge and
  pitch::

      X: (m - X_udot) u_dot + m z_G q_dot = X + m v r - m w q - m z_G p r
      M: ... + m z_G u_dot  (the seed's pitch row, u_dot = 0 at constant surge)

Rigid-body signs follow Fossen's rigid-body equations with the centre of gravity at
the origin, e.g. m (v_dot + u r - w p) = Y and Iz r_dot + (Iy - Ix) p q = N, not the
paper's typesetting. h = z_G - z_B is the metacentric height (W = B).

All building blocks are elementwise: called from Python they accept numpy arrays
(many states at once); the simulator compiles the same functions with numba.
The coefficients here are SI; :mod:`auvtui.model.vehicle` holds them in prime form and
:func:`auvtui.model.vehicle.kernel_params` converts (this module does not know the vehicle type).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

#: A scalar or an array of samples: the physics below is elementwise.
Elementwise = float | np.ndarray
_F = TypeVar("_F", bound=Callable[..., Any])

# The physics below is plain Python that the kernels inline. numba learns of it only
# when a kernel module is imported (jitcache.kernel_jit calls register_jitables), so
# importing this module (the TUI's first screen, the session checks) costs no numba.
_JITABLES: list[Callable[..., Any]] = []


def register_jitable(fn: _F) -> _F:
    """numba.extending.register_jitable, applied when a kernel module needs it."""
    _JITABLES.append(fn)
    return fn


def register_jitables() -> None:
    """Register the physics with numba (idempotent; called by jitcache.kernel_jit)."""
    from numba.extending import register_jitable as numba_register_jitable

    while _JITABLES:
        numba_register_jitable(_JITABLES.pop(0))


DOFS = ("Y", "Z", "K", "M", "N")
DOF_NAMES = {"Y": "sway", "Z": "heave", "K": "roll", "M": "pitch", "N": "yaw", "X": "surge"}
ACCELERATIONS = ("v_dot", "w_dot", "p_dot", "q_dot", "r_dot")
STATES = ("v", "w", "p", "q", "r", "x", "y", "z", "phi", "theta", "psi", "dr", "ds", "db")
STATE_INDEX = {name: i for i, name in enumerate(STATES)}
SURFACES = ("rudder", "stern_plane", "bow_plane")
SURFACE_STATE = {"rudder": "dr", "stern_plane": "ds", "bow_plane": "db"}
N_STATES = len(STATES)


@dataclass(frozen=True)
class Term:
    """One hydrodynamic term: ``coefficient x regressor`` in equation ``dof``.

    ``rates`` is the number of angular rates in the regressor (k of the prime
    system); ``equation`` names the paper's equation; ``extension`` marks terms
    beyond the seed model."""

    name: str
    dof: str
    regressor: str
    rates: int
    equation: str
    index: int
    extension: bool = False
    optional: bool = False  # identified only when asked for (the constant force/moment terms)
    group: str = "seed"  # seed, extension, constant or one of EXTRA_GROUPS

    @property
    def length_power(self) -> int:
        """n of 0.5 rho L^n: 2 + k for forces (X, Y, Z), 3 + k for moments (K, M, N)."""
        return (2 if self.dof in ("X", "Y", "Z") else 3) + self.rates

    @property
    def is_constant(self) -> bool:
        """u^2 (or u|u|) alone: a constant at constant speed (it is the SVR intercept)."""
        return self.regressor in ("u^2", "u|u|")

    def function(
        self,
        u: Elementwise,
        v: Elementwise,
        w: Elementwise,
        p: Elementwise,
        q: Elementwise,
        r: Elementwise,
        dr: Elementwise,
        ds: Elementwise,
        db: Elementwise,
        n: Elementwise = 0.0,
        phi: Elementwise = 0.0,
        theta: Elementwise = 0.0,
        c: Elementwise = 1.0,
        length: Elementwise = 1.0,
    ) -> np.ndarray:
        """This term's regressor on scalars or arrays (from :func:`all_regressors`): n the
        propeller speed (rev/s), c = sqrt(g L) (m/s), ``length`` the hull length L (1 in the
        prime system), in the units of the other arguments."""
        value = all_regressors(u, v, w, p, q, r, dr, ds, db, n, phi, theta, c, length)[self.index]
        shape = np.broadcast(u, v, w, p, q, r, dr, ds, db, n, phi, theta, c, length).shape
        return np.broadcast_to(value, shape) + 0.0


def _terms() -> tuple[Term, ...]:
    # name, dof, regressor text, angular rates, extension; order = regressors() order
    rows = (
        ("Y_rr", "Y", "r|r|", 2, False),
        ("Y_r", "Y", "u r", 1, False),
        ("Y_wp", "Y", "w p", 1, False),
        ("Y_vr", "Y", "sign(v) V |r|", 1, False),
        ("Y_v", "Y", "u v", 0, False),
        ("Y_vv", "Y", "v V", 0, False),
        ("Y_dr", "Y", "u^2 dr", 0, False),
        ("Z_q", "Z", "u q", 1, False),
        ("Z_uu", "Z", "u^2", 0, False),
        ("Z_w", "Z", "u w", 0, False),
        ("Z_ww", "Z", "w V", 0, False),
        ("Z_vv", "Z", "v^2", 0, False),
        ("Z_ds", "Z", "u^2 ds", 0, False),
        ("Z_db", "Z", "u^2 db", 0, False),
        ("K_r", "K", "u r", 1, False),
        ("K_v", "K", "u v", 0, False),
        ("K_p", "K", "u p", 1, True),
        ("K_pp", "K", "p|p|", 2, True),
        ("M_q", "M", "u q", 1, False),
        ("M_wq", "M", "V q", 1, False),
        ("M_uu", "M", "u^2", 0, False),
        ("M_w", "M", "u w", 0, False),
        ("M_vv", "M", "v^2", 0, False),
        ("M_ds", "M", "u^2 ds", 0, False),
        ("M_db", "M", "u^2 db", 0, False),
        ("M_qq", "M", "q|q|", 2, True),
        ("N_rr", "N", "r|r|", 2, False),
        ("N_r", "N", "u r", 1, False),
        ("N_vr", "N", "V r", 1, False),
        ("N_v", "N", "u v", 0, False),
        ("N_dr", "N", "u^2 dr", 0, False),
    )
    eq = {"Y": "Eq. (2)", "Z": "Eq. (3)", "K": "Eq. (4)", "M": "Eq. (5)", "N": "Eq. (6)"}
    return tuple(
        Term(n, d, reg, k, eq[d], i, ext, group="extension" if ext else "seed")
        for i, (n, d, reg, k, ext) in enumerate(rows)
    )


def _constant_terms(first: int) -> tuple[Term, ...]:
    # constant force / moment of a real vehicle (trim, propeller torque in roll), scaled with the
    # dynamic pressure like Z_uu and M_uu: regressor u^2, so a constant at constant speed
    rows = (("Y_0", "Y", "Eq. (2)"), ("K_0", "K", "Eq. (4)"), ("N_0", "N", "Eq. (6)"))
    return tuple(
        Term(n, d, "u^2", 0, eq, first + i, extension=True, optional=True, group="constant")
        for i, (n, d, eq) in enumerate(rows)
    )


#: the groups of :data:`EXTRA_TERMS`: a session names the first three in
#: ``identification.extra_terms``; ``surge`` comes with ``identification.model: 6dof``
EXTRA_GROUPS = ("propeller_torque", "biases", "speed_damping", "cross_flow", "strip_cross_flow", "surge")


def _extra_terms(first: int) -> tuple[Term, ...]:
    # name, dof, regressor text, angular rates (n counts as one), group; order = extra_regressors()
    rows = (
        ("K_nn", "K", "n|n|", 2, "propeller_torque"),
        ("K_un", "K", "u|n|", 1, "propeller_torque"),
        ("Z_B", "Z", "g L cos(theta) cos(phi)", 0, "biases"),
        ("M_B", "M", "g L cos(theta) cos(phi)", 0, "biases"),
        ("Y_v0", "Y", "c v", 0, "speed_damping"),
        ("Y_r0", "Y", "c r", 1, "speed_damping"),
        ("Z_w0", "Z", "c w", 0, "speed_damping"),
        ("Z_q0", "Z", "c q", 1, "speed_damping"),
        ("K_p0", "K", "c p", 1, "speed_damping"),
        ("M_w0", "M", "c w", 0, "speed_damping"),
        ("M_q0", "M", "c q", 1, "speed_damping"),
        ("N_v0", "N", "c v", 0, "speed_damping"),
        ("N_r0", "N", "c r", 1, "speed_damping"),
        ("X_u0", "X", "c u", 0, "speed_damping"),
        ("X_uu", "X", "u|u|", 0, "surge"),
        ("X_vv", "X", "v^2", 0, "surge"),
        ("X_ww", "X", "w^2", 0, "surge"),
        ("X_rr", "X", "r^2", 2, "surge"),
        ("X_qq", "X", "q^2", 2, "surge"),
        ("X_vr", "X", "v r", 1, "surge"),
        ("X_wq", "X", "w q", 1, "surge"),
        ("X_drdr", "X", "u^2 dr^2", 0, "surge"),
        ("X_dsds", "X", "u^2 ds^2", 0, "surge"),
        ("X_dbdb", "X", "u^2 db^2", 0, "surge"),
        ("X_nn", "X", "n|n|", 2, "surge"),
        ("X_un", "X", "u|n|", 1, "surge"),
        ("X_T", "X", "g L", 0, "surge"),
        ("M_ww", "M", "w V", 0, "cross_flow"),
        ("N_vv", "N", "v V", 0, "cross_flow"),
        ("Y_cf", "Y", "int |v + x r| (v + x r) dx / L", 0, "strip_cross_flow"),
        ("N_cf", "N", "int x |v + x r| (v + x r) dx / L^2", 0, "strip_cross_flow"),
        ("Z_cf", "Z", "int |w - x q| (w - x q) dx / L", 0, "strip_cross_flow"),
        ("M_cf", "M", "-int x |w - x q| (w - x q) dx / L^2", 0, "strip_cross_flow"),
    )
    eq = {"X": "Eq. (X)", "Y": "Eq. (2)", "Z": "Eq. (3)", "K": "Eq. (4)", "M": "Eq. (5)", "N": "Eq. (6)"}
    return tuple(
        Term(n, d, reg, k, eq[d], first + i, extension=True, optional=True, group=g)
        for i, (n, d, reg, k, g) in enumerate(rows)
    )


#: Every hydrodynamic term: the paper's 28 plus the damping extensions K_p, K_pp, M_qq.
TERMS: tuple[Term, ...] = _terms()
#: Optional constant terms Y_0, K_0, N_0 (regressor u^2, 0 in every bundled vehicle): identified
#: only when a session asks for them (``identification.constant_terms``) or lists them.
CONSTANT_TERMS: tuple[Term, ...] = _constant_terms(len(TERMS))
#: The seed model's terms as the simulator sums them: :data:`TERMS` then :data:`CONSTANT_TERMS`,
#: the order of :func:`regressors`.
BASE_TERMS: tuple[Term, ...] = TERMS + CONSTANT_TERMS
N_BASE_TERMS = len(BASE_TERMS)
#: The terms of a real torpedo AUV beyond the seed model (propeller torque, biases,
#: speed-independent damping, the surge equation), the order of :func:`extra_regressors`.
EXTRA_TERMS: tuple[Term, ...] = _extra_terms(N_BASE_TERMS)
#: Every term, in the order of :func:`all_regressors` (the columns of C).
ALL_TERMS: tuple[Term, ...] = BASE_TERMS + EXTRA_TERMS
TERM_BY_NAME = {t.name: t for t in ALL_TERMS}
N_TERMS = len(ALL_TERMS)
#: The equations: the seed's five (:data:`DOFS`) and surge, row 5 of C and of Eq. (1) in 6-DOF.
SURGE = "X"
DOFS6 = DOFS + (SURGE,)
TERMS_BY_DOF = {d: tuple(t for t in ALL_TERMS if t.dof == d) for d in DOFS6}
EXTRA_GROUP_TERMS = {g: tuple(t.name for t in EXTRA_TERMS if t.group == g) for g in EXTRA_GROUPS}


@register_jitable
def regressors(
    u: Elementwise,
    v: Elementwise,
    w: Elementwise,
    p: Elementwise,
    q: Elementwise,
    r: Elementwise,
    dr: Elementwise,
    ds: Elementwise,
    db: Elementwise,
) -> tuple[Elementwise, ...]:
    """Regressor of every term of :data:`ALL_TERMS`, in that order (Eq. 2-6 and Eq. 9).

    The single source of truth: the simulator sums coefficient x regressor with
    it and identification builds its regressor matrix with it."""
    V = np.sqrt(v * v + w * w)
    uu = u * u
    return (
        r * np.abs(r),  # Y_rr
        u * r,  # Y_r
        w * p,  # Y_wp
        np.sign(v) * V * np.abs(r),  # Y_vr  (seed Y_v|r|)
        u * v,  # Y_v
        v * V,  # Y_vv  (seed Y_v|v|: v sqrt(v^2 + w^2))
        uu * dr,  # Y_dr
        u * q,  # Z_q
        uu + 0.0 * v,  # Z_uu  (constant at constant speed)
        u * w,  # Z_w
        w * V,  # Z_ww  (seed Z_w|w|)
        v * v,  # Z_vv
        uu * ds,  # Z_ds  (u^2 ds, see module docstring)
        uu * db,  # Z_db
        u * r,  # K_r
        u * v,  # K_v
        u * p,  # K_p   (extension: linear roll damping)
        p * np.abs(p),  # K_pp  (extension: quadratic roll damping)
        u * q,  # M_q
        V * q,  # M_wq  (seed M_|w|q)
        uu + 0.0 * v,  # M_uu
        u * w,  # M_w
        v * v,  # M_vv
        uu * ds,  # M_ds
        uu * db,  # M_db
        q * np.abs(q),  # M_qq  (extension: quadratic pitch damping)
        r * np.abs(r),  # N_rr
        u * r,  # N_r
        V * r,  # N_vr  (seed N_|v|r)
        u * v,  # N_v
        uu * dr,  # N_dr
        uu + 0.0 * v,  # Y_0   (optional constant terms, see CONSTANT_TERMS)
        uu + 0.0 * v,  # K_0
        uu + 0.0 * v,  # N_0
    )


@register_jitable
def strip_integrals(a: Elementwise, b: Elementwise, h: Elementwise) -> tuple[Elementwise, Elementwise]:
    """The strip-theory cross-flow integrals of a hull from station -h to h (x forward, m):
    (int |s| s dx, int x |s| s dx) with the cross-flow velocity s = a + x b of station x
    (a = v, b = r in the horizontal plane; a = w, b = -q in the vertical plane).

    Closed form: |s| s = sign(s) s^2 is a polynomial on each side of the station
    x0 = -a / b where the cross-flow changes sign (the pivot point), so each integral is two
    polynomial pieces split at x0 clipped to the hull; when s keeps its sign along the hull
    the split point does not matter (both pieces carry the same sign), so x0 needs no care
    at b = 0. No quadrature error, no singularity at b = 0, elementwise and numba-compilable."""
    s_hi = a + b * h
    s_lo = a - b * h
    x0 = np.minimum(np.maximum(-a * b / (b * b + 1e-300), -h), h)
    aa, ab, bb = a * a, a * b, b * b
    h2, h3, h4 = h * h, h * h * h, h * h * h * h
    x2, x3, x4 = x0 * x0, x0 * x0 * x0, x0 * x0 * x0 * x0
    # int (a + x b)^2 dx and int x (a + x b)^2 dx from x0 to h and from -h to x0
    p0_hi = aa * (h - x0) + ab * (h2 - x2) + bb * (h3 - x3) / 3.0
    p0_lo = aa * (x0 + h) + ab * (x2 - h2) + bb * (x3 + h3) / 3.0
    p1_hi = aa * (h2 - x2) / 2.0 + 2.0 * ab * (h3 - x3) / 3.0 + bb * (h4 - x4) / 4.0
    p1_lo = aa * (x2 - h2) / 2.0 + 2.0 * ab * (x3 + h3) / 3.0 + bb * (x4 - h4) / 4.0
    g_hi, g_lo = np.sign(s_hi), np.sign(s_lo)
    return g_hi * p0_hi + g_lo * p0_lo, g_hi * p1_hi + g_lo * p1_lo


@register_jitable
def extra_regressors(
    u: Elementwise,
    v: Elementwise,
    w: Elementwise,
    p: Elementwise,
    q: Elementwise,
    r: Elementwise,
    dr: Elementwise,
    ds: Elementwise,
    db: Elementwise,
    n: Elementwise,
    phi: Elementwise,
    theta: Elementwise,
    c: Elementwise,
    length: Elementwise,
) -> tuple[Elementwise, ...]:
    """Regressor of every term of :data:`EXTRA_TERMS`, in that order: ``n`` the propeller
    speed (rev/s), ``c`` = sqrt(g L) (m/s; g L is c^2), ``length`` the hull length L (m; 1 in
    the prime system) over which :func:`strip_integrals` runs."""
    an = np.abs(n)
    yh, nh = strip_integrals(v, r, 0.5 * length)
    zh, mh = strip_integrals(w, -q, 0.5 * length)
    V = np.sqrt(v * v + w * w)
    hs = c * c * np.cos(theta) * np.cos(phi)
    uu = u * u
    return (
        n * an,  # K_nn  propeller torque, K_Q(0) part
        u * an,  # K_un  propeller torque, advance-ratio part
        hs,  # Z_B   net buoyancy
        hs + 0.0 * v,  # M_B   its moment
        c * v,  # Y_v0  speed-independent linear damping
        c * r,  # Y_r0
        c * w,  # Z_w0
        c * q,  # Z_q0
        c * p,  # K_p0
        c * w,  # M_w0
        c * q,  # M_q0
        c * v,  # N_v0
        c * r,  # N_r0
        c * u,  # X_u0
        u * np.abs(u),  # X_uu  surge drag
        v * v,  # X_vv
        w * w,  # X_ww
        r * r,  # X_rr
        q * q,  # X_qq
        v * r,  # X_vr
        w * q,  # X_wq
        uu * dr * dr,  # X_drdr  fin drag
        uu * ds * ds,  # X_dsds
        uu * db * db,  # X_dbdb
        n * an,  # X_nn  thrust, K_T(0) part
        u * an,  # X_un  thrust, advance-ratio part
        c * c + 0.0 * v,  # X_T   constant thrust
        w * V,  # M_ww  cross-flow drag moment (Prestero's M_w|w|)
        v * V,  # N_vv  (Prestero's N_v|v|)
        yh / length,  # Y_cf  strip cross-flow drag of the hull, horizontal plane
        nh / (length * length),  # N_cf
        zh / length,  # Z_cf  vertical plane (heave velocity w - x q at station x)
        -mh / (length * length),  # M_cf
    )


def all_regressors(
    u: Elementwise,
    v: Elementwise,
    w: Elementwise,
    p: Elementwise,
    q: Elementwise,
    r: Elementwise,
    dr: Elementwise,
    ds: Elementwise,
    db: Elementwise,
    n: Elementwise = 0.0,
    phi: Elementwise = 0.0,
    theta: Elementwise = 0.0,
    c: Elementwise = 1.0,
    length: Elementwise = 1.0,
) -> tuple[Elementwise, ...]:
    """:func:`regressors` then :func:`extra_regressors`: every term of :data:`ALL_TERMS`
    (numpy; the identification's regressor matrix and :meth:`Term.function`; ``length`` the
    hull length, 1 in the prime system)."""
    return regressors(u, v, w, p, q, r, dr, ds, db) + extra_regressors(
        u, v, w, p, q, r, dr, ds, db, n, phi, theta, c, length
    )


@dataclass(frozen=True)
class AddedMass:
    """An added-mass (inertial) coefficient: Eq. (1) entry (row, column)."""

    name: str
    row: int
    col: int
    length_power: int
    extension: bool = False


#: The paper's 10 added-mass terms plus the K_pdot extension (:data:`SURGE_ADDED_MASS`
#: holds the surge equation's X_udot, row and column 5 of the 6-DOF Eq. 1).
ADDED_MASS: tuple[AddedMass, ...] = (
    AddedMass("Y_vdot", 0, 0, 3),
    AddedMass("Y_pdot", 0, 2, 4),
    AddedMass("Y_rdot", 0, 4, 4),
    AddedMass("Z_wdot", 1, 1, 3),
    AddedMass("Z_qdot", 1, 3, 4),
    AddedMass("K_vdot", 2, 0, 4),
    AddedMass("K_pdot", 2, 2, 5, extension=True),
    AddedMass("M_wdot", 3, 1, 4),
    AddedMass("M_qdot", 3, 3, 5),
    AddedMass("N_vdot", 4, 0, 4),
    AddedMass("N_rdot", 4, 4, 5),
)
SURGE_ADDED_MASS: tuple[AddedMass, ...] = (AddedMass("X_udot", 5, 5, 3, extension=True),)
SURGE_ADDED_MASS_NAMES = frozenset(a.name for a in SURGE_ADDED_MASS)
ALL_ADDED_MASS: tuple[AddedMass, ...] = ADDED_MASS + SURGE_ADDED_MASS
ADDED_MASS_BY_NAME = {a.name: a for a in ALL_ADDED_MASS}


@register_jitable
def rigid_body_restoring(
    u: Elementwise,
    v: Elementwise,
    w: Elementwise,
    p: Elementwise,
    q: Elementwise,
    r: Elementwise,
    phi: Elementwise,
    theta: Elementwise,
    m: Elementwise,
    Ix: Elementwise,
    Iy: Elementwise,
    Iz: Elementwise,
    mgh: Elementwise,
    mzg: Elementwise,
) -> tuple[Elementwise, Elementwise, Elementwise, Elementwise, Elementwise]:
    """The known (not identified) terms of Eq. (2)-(6), moved to the right-hand side:
    rigid-body Coriolis and centripetal forces -C_RB(nu) nu (Fossen, centre of gravity
    at r_G = (0, 0, z_G), ``mzg`` = m z_G; 0 puts it at the origin, as the paper does)
    and the hydrostatic restoring moments of a neutrally buoyant body with metacentric
    height h (``mgh`` = m g h)."""
    fY = -m * u * r + m * w * p - mzg * q * r  # Eq. (2)
    fZ = m * u * q - m * v * p + mzg * (p * p + q * q)  # Eq. (3)
    fK = -mgh * np.cos(theta) * np.sin(phi) - (Iz - Iy) * q * r + mzg * (u * r - w * p)  # Eq. (4)
    fM = -mgh * np.sin(theta) - (Ix - Iz) * r * p + mzg * (v * r - w * q)  # Eq. (5)
    fN = -(Iy - Ix) * p * q  # Eq. (6)
    return fY, fZ, fK, fM, fN


@register_jitable
def hydrodynamic_forces(
    reg: tuple[Elementwise, ...],
    C: np.ndarray,
) -> tuple[Elementwise, Elementwise, Elementwise, Elementwise, Elementwise]:
    """Sum of coefficient x regressor per DOF over the seed model's terms (``reg`` from
    :func:`regressors`); ``C`` is (6, N_TERMS) in SI, rows Y, Z, K, M, N, X, with zeros
    where a term belongs to another DOF."""
    fY = 0.0 * reg[0]
    fZ = 0.0 * reg[0]
    fK = 0.0 * reg[0]
    fM = 0.0 * reg[0]
    fN = 0.0 * reg[0]
    for k in range(len(reg)):
        fY = fY + C[0, k] * reg[k]
        fZ = fZ + C[1, k] * reg[k]
        fK = fK + C[2, k] * reg[k]
        fM = fM + C[3, k] * reg[k]
        fN = fN + C[4, k] * reg[k]
    return fY, fZ, fK, fM, fN


@register_jitable
def extra_forces(
    ereg: tuple[Elementwise, ...],
    C: np.ndarray,
    fY: Elementwise,
    fZ: Elementwise,
    fK: Elementwise,
    fM: Elementwise,
    fN: Elementwise,
) -> tuple[Elementwise, Elementwise, Elementwise, Elementwise, Elementwise]:
    """``fY .. fN`` plus the terms of :data:`EXTRA_TERMS` (``ereg`` from
    :func:`extra_regressors`, columns N_BASE_TERMS on of ``C``)."""
    base = C.shape[1] - len(ereg)
    for k in range(len(ereg)):
        fY = fY + C[0, base + k] * ereg[k]
        fZ = fZ + C[1, base + k] * ereg[k]
        fK = fK + C[2, base + k] * ereg[k]
        fM = fM + C[3, base + k] * ereg[k]
        fN = fN + C[4, base + k] * ereg[k]
    return fY, fZ, fK, fM, fN


@register_jitable
def kinematics(
    u: Elementwise,
    v: Elementwise,
    w: Elementwise,
    p: Elementwise,
    q: Elementwise,
    r: Elementwise,
    phi: Elementwise,
    theta: Elementwise,
    psi: Elementwise,
) -> tuple[Elementwise, Elementwise, Elementwise, Elementwise, Elementwise, Elementwise]:
    """Earth-fixed position and Euler-angle rates (ZYX convention, Fossen Eq. 2.18, 2.29)."""
    cphi, sphi = np.cos(phi), np.sin(phi)
    cth, sth = np.cos(theta), np.sin(theta)
    cpsi, spsi = np.cos(psi), np.sin(psi)
    xd = u * cpsi * cth + v * (cpsi * sth * sphi - spsi * cphi) + w * (spsi * sphi + cpsi * cphi * sth)
    yd = u * spsi * cth + v * (cpsi * cphi + sphi * sth * spsi) + w * (sth * spsi * cphi - cpsi * sphi)
    zd, phid, thetad, psid = attitude_rates(u, v, w, p, q, r, cphi, sphi, cth, sth)
    return xd, yd, zd, phid, thetad, psid


@register_jitable
def attitude_rates(
    u: Elementwise,
    v: Elementwise,
    w: Elementwise,
    p: Elementwise,
    q: Elementwise,
    r: Elementwise,
    cphi: Elementwise,
    sphi: Elementwise,
    cth: Elementwise,
    sth: Elementwise,
) -> tuple[Elementwise, Elementwise, Elementwise, Elementwise]:
    """z_dot and the Euler-angle rates of :func:`kinematics` from the cosines and sines of
    phi and theta: without x_dot and y_dot, which need psi's and feed no other state (the
    refinement's flights leave them out)."""
    zd = -u * sth + v * cth * sphi + w * cth * cphi
    phid = p + (q * sphi + r * cphi) * sth / cth
    thetad = q * cphi - r * sphi
    psid = (q * sphi + r * cphi) / cth
    return zd, phid, thetad, psid


@register_jitable
def servo_rate(
    delta: Elementwise, command: Elementwise, max_rad: float, rate_rad_s: float, time_constant: float
) -> Elementwise:
    """Deflection rate of a rate-limited servo, an ODE state of the simulation.

    The command is clipped to +-max; the servo follows it as a first-order lag of
    ``time_constant`` near the target and at the rate limit far from it, joined
    smoothly: rate x tanh(error / (rate x time_constant)). The right-hand side is
    smooth, so RK4 keeps its 4th order through rudder moves, and the deflection
    never passes the command (so never passes the limit)."""
    target = np.minimum(np.maximum(command, -max_rad), max_rad)
    return rate_rad_s * np.tanh((target - delta) / (rate_rad_s * time_constant))


@register_jitable
def accelerations(
    v: Elementwise,
    w: Elementwise,
    p: Elementwise,
    q: Elementwise,
    r: Elementwise,
    phi: Elementwise,
    theta: Elementwise,
    dr: Elementwise,
    ds: Elementwise,
    db: Elementwise,
    u: Elementwise,
    C: np.ndarray,
    minv: np.ndarray,
    m: Elementwise,
    Ix: Elementwise,
    Iy: Elementwise,
    Iz: Elementwise,
    mgh: Elementwise,
    mzg: Elementwise,
    c: Elementwise,
    extra: Elementwise,
    length: Elementwise,
) -> tuple[Elementwise, Elementwise, Elementwise, Elementwise, Elementwise]:
    """Eq. (1) solved for (v_dot, w_dot, p_dot, q_dot, r_dot): inverse mass matrix
    times the forces of Eq. (2)-(6). ``extra`` != 0 adds the terms of :data:`EXTRA_TERMS`
    (no propeller signal here: n = 0; ``c`` = sqrt(g L), ``length`` = L)."""
    reg = regressors(u, v, w, p, q, r, dr, ds, db)
    hY, hZ, hK, hM, hN = hydrodynamic_forces(reg, C)
    if extra != 0.0:
        ereg = extra_regressors(u, v, w, p, q, r, dr, ds, db, 0.0 * v, phi, theta, c, length)
        hY, hZ, hK, hM, hN = extra_forces(ereg, C, hY, hZ, hK, hM, hN)
    gY, gZ, gK, gM, gN = rigid_body_restoring(u, v, w, p, q, r, phi, theta, m, Ix, Iy, Iz, mgh, mzg)
    f0, f1, f2, f3, f4 = hY + gY, hZ + gZ, hK + gK, hM + gM, hN + gN
    vd = minv[0, 0] * f0 + minv[0, 1] * f1 + minv[0, 2] * f2 + minv[0, 3] * f3 + minv[0, 4] * f4
    wd = minv[1, 0] * f0 + minv[1, 1] * f1 + minv[1, 2] * f2 + minv[1, 3] * f3 + minv[1, 4] * f4
    pd = minv[2, 0] * f0 + minv[2, 1] * f1 + minv[2, 2] * f2 + minv[2, 3] * f3 + minv[2, 4] * f4
    qd = minv[3, 0] * f0 + minv[3, 1] * f1 + minv[3, 2] * f2 + minv[3, 3] * f3 + minv[3, 4] * f4
    rd = minv[4, 0] * f0 + minv[4, 1] * f1 + minv[4, 2] * f2 + minv[4, 3] * f3 + minv[4, 4] * f4
    return vd, wd, pd, qd, rd


@register_jitable
def surge_rigid_body(
    u: Elementwise,
    v: Elementwise,
    w: Elementwise,
    p: Elementwise,
    q: Elementwise,
    r: Elementwise,
    m: Elementwise,
    mzg: Elementwise,
) -> Elementwise:
    """The known terms of the surge equation moved to the right-hand side (Fossen's
    rigid-body equations, r_G = (0, 0, z_G)): m v r - m w q - m z_G p r."""
    return m * v * r - m * w * q - mzg * p * r


@register_jitable
def accelerations6(
    v: Elementwise,
    w: Elementwise,
    p: Elementwise,
    q: Elementwise,
    r: Elementwise,
    phi: Elementwise,
    theta: Elementwise,
    dr: Elementwise,
    ds: Elementwise,
    db: Elementwise,
    u: Elementwise,
    n: Elementwise,
    C: np.ndarray,
    minv6: np.ndarray,
    m: Elementwise,
    Ix: Elementwise,
    Iy: Elementwise,
    Iz: Elementwise,
    mgh: Elementwise,
    mzg: Elementwise,
    c: Elementwise,
    length: Elementwise,
) -> tuple[Elementwise, Elementwise, Elementwise, Elementwise, Elementwise, Elementwise]:
    """The 6-DOF Eq. (1) solved for (v_dot, w_dot, p_dot, q_dot, r_dot, u_dot): the seed's
    five equations with u a state, and the surge equation; ``n`` the propeller speed
    (rev/s), ``minv6`` the inverse 6x6 mass matrix (rows and columns Y Z K M N X), ``length`` = L."""
    reg = regressors(u, v, w, p, q, r, dr, ds, db)
    hY, hZ, hK, hM, hN = hydrodynamic_forces(reg, C)
    ereg = extra_regressors(u, v, w, p, q, r, dr, ds, db, n, phi, theta, c, length)
    hY, hZ, hK, hM, hN = extra_forces(ereg, C, hY, hZ, hK, hM, hN)
    base = C.shape[1] - len(ereg)
    hX = 0.0 * reg[0]
    for k in range(len(ereg)):
        hX = hX + C[5, base + k] * ereg[k]
    gY, gZ, gK, gM, gN = rigid_body_restoring(u, v, w, p, q, r, phi, theta, m, Ix, Iy, Iz, mgh, mzg)
    f0, f1, f2, f3, f4 = hY + gY, hZ + gZ, hK + gK, hM + gM, hN + gN
    f5 = hX + surge_rigid_body(u, v, w, p, q, r, m, mzg)
    M = minv6
    vd = M[0, 0] * f0 + M[0, 1] * f1 + M[0, 2] * f2 + M[0, 3] * f3 + M[0, 4] * f4 + M[0, 5] * f5
    wd = M[1, 0] * f0 + M[1, 1] * f1 + M[1, 2] * f2 + M[1, 3] * f3 + M[1, 4] * f4 + M[1, 5] * f5
    pd = M[2, 0] * f0 + M[2, 1] * f1 + M[2, 2] * f2 + M[2, 3] * f3 + M[2, 4] * f4 + M[2, 5] * f5
    qd = M[3, 0] * f0 + M[3, 1] * f1 + M[3, 2] * f2 + M[3, 3] * f3 + M[3, 4] * f4 + M[3, 5] * f5
    rd = M[4, 0] * f0 + M[4, 1] * f1 + M[4, 2] * f2 + M[4, 3] * f3 + M[4, 4] * f4 + M[4, 5] * f5
    ud = M[5, 0] * f0 + M[5, 1] * f1 + M[5, 2] * f2 + M[5, 3] * f3 + M[5, 4] * f4 + M[5, 5] * f5
    return vd, wd, pd, qd, rd, ud


@register_jitable
def state_rates(
    x: np.ndarray,
    cmd: np.ndarray,
    C: np.ndarray,
    minv: np.ndarray,
    phys: np.ndarray | Sequence[Elementwise],
    servo: np.ndarray,
) -> tuple[Elementwise, ...]:
    """The whole right-hand side: d(state)/dt as a 14-tuple.

    ``x`` is indexed by state (x[0] = v ...): a 1-D state, or a (14, N) array of
    N states at once. ``cmd`` holds the commanded deflections (rad) of rudder,
    stern plane, bow plane; ``phys`` = (u, m, Ix, Iy, Iz, m g h, L, m z_G, sqrt(g L),
    extra, strip length) in SI (:data:`PHYS`); ``servo`` rows = surfaces, columns = (max rad, rate rad/s,
    time constant s)."""
    u, m, Ix, Iy, Iz, mgh = phys[0], phys[1], phys[2], phys[3], phys[4], phys[5]
    mzg = phys[7]
    v, w, p, q, r = x[0], x[1], x[2], x[3], x[4]
    phi, theta, psi = x[8], x[9], x[10]
    dr, ds, db = x[11], x[12], x[13]
    vd, wd, pd, qd, rd = accelerations(
        v, w, p, q, r, phi, theta, dr, ds, db, u, C, minv, m, Ix, Iy, Iz, mgh, mzg, phys[8], phys[9], phys[10]
    )
    xd, yd, zd, phid, thetad, psid = kinematics(u, v, w, p, q, r, phi, theta, psi)
    drd = servo_rate(dr, cmd[0], servo[0, 0], servo[0, 1], servo[0, 2])
    dsd = servo_rate(ds, cmd[1], servo[1, 0], servo[1, 1], servo[1, 2])
    dbd = servo_rate(db, cmd[2], servo[2, 0], servo[2, 1], servo[2, 2])
    return vd, wd, pd, qd, rd, xd, yd, zd, phid, thetad, psid, drd, dsd, dbd


#: the entries of ``phys``, the kernels' physical constants (SI): the surge speed (constant
#: surge), mass, inertias, m g h, L, m z_G, c = sqrt(g L) (the reference speed of the
#: speed-independent terms) and ``extra`` (1 when a term of EXTRA_TERMS in the five seed
#: equations is non-zero: the kernels then add them, else they skip their regressors) and the
#: length the strip cross-flow integrals run over (the vehicle's cross_flow_extent x L)
PHYS = ("u", "m", "Ix", "Iy", "Iz", "mgh", "L", "mzg", "c", "extra", "Lcf")


@dataclass(frozen=True)
class KernelParams:
    """Plain arrays of one vehicle at one speed, as the compiled simulator takes them."""

    C: np.ndarray  # (6, N_TERMS) SI coefficients, rows Y, Z, K, M, N, X
    minv: np.ndarray  # (5, 5) inverse SI mass matrix of Eq. (1)
    phys: np.ndarray  # (11,) see PHYS
    servo: np.ndarray  # (3, 3) max rad, rate rad/s, time constant s
    minv6: np.ndarray | None = None  # (6, 6) inverse of the 6-DOF Eq. (1), rows Y Z K M N X


def rates_many(states: np.ndarray, commands: np.ndarray, params: KernelParams) -> np.ndarray:
    """Right-hand side on many states at once: ``states`` (N, 14), ``commands``
    (N, 3) -> (N, 14). Pure numpy (the same functions the simulator compiles)."""
    X = np.asarray(states, dtype=float).T
    cmd = np.asarray(commands, dtype=float).T
    out = state_rates(X, cmd, params.C, params.minv, params.phys, params.servo)
    n = X.shape[1] if X.ndim == 2 else 1
    return np.stack([np.broadcast_to(np.asarray(col, dtype=float), (n,)) for col in out], axis=1)
