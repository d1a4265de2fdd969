# C types for plant/model.py when hydraulic_vsc.compiled compiles it (Cython's augmenting .pxd): the .py
# stays the one source of the physics.
import cython
from libc cimport math   # math.sqrt and isfinite on C doubles: the C functions Python's call

from .integrator cimport State, System

cpdef double signed_root(double dp, double dp_lam)

cdef (double, double) _orifices(double g, double x_sp, double p_i, double p_o, double p_s, double p_e,
                                double dp_lam)

cdef class RightHandSide(System):
    cdef public double g, A_i, A_o, d, k_e, x_e, m_a, p_s, p_e, dp_lam, p_cav, c_i, c_o, spool, tau, k_sp, x_sp_max
    cdef public bint moving

    @cython.locals(q_i=cython.double, q_o=cython.double, dp_i=cython.double, dp_o=cython.double)
    cpdef State derivatives(self, double x, double v, double p_i, double p_o, double x_sp)
