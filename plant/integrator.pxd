# C types for plant/integrator.py when hydraulic_vsc.compiled compiles it (Cython's augmenting .pxd).
import cython

cdef class DormandPrince:
    cdef public double rtol
    cdef public tuple atol
    cdef public long max_steps
    cdef public object h

    @cython.locals(a21=cython.double, a31=cython.double, a32=cython.double, a41=cython.double,
                   a42=cython.double, a43=cython.double, a51=cython.double, a52=cython.double,
                   a53=cython.double, a54=cython.double, a61=cython.double, a62=cython.double,
                   a63=cython.double, a64=cython.double, a65=cython.double, b1=cython.double,
                   b3=cython.double, b4=cython.double, b5=cython.double, b6=cython.double,
                   e1=cython.double, e3=cython.double, e4=cython.double, e5=cython.double,
                   e6=cython.double, e7=cython.double, rtol=cython.double, t=cython.double,
                   hh=cython.double, err=cython.double, e=cython.double, last=cython.bint, n=cython.long)
    cpdef tuple integrate(self, f, y, double span)
