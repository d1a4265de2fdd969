# C types for plant/model.py when hydraulic_vsc.compiled compiles it (Cython's augmenting .pxd): the .py
# stays the one source of the physics.
import cython

cpdef double signed_root(double dp, double dp_lam)

cdef tuple _orifices(double g, double x_sp, double p_i, double p_o, double p_s, double p_e, double dp_lam)
