# C types for plant/integrator.py when hydraulic_vsc.compiled compiles it (Cython's augmenting .pxd): the five
# states and every stage stay C doubles, and the System's derivatives are a C call through its vtable.
import cython
from libc cimport math   # math.sqrt and isfinite on C doubles: the C functions Python's call

ctypedef (double, double, double, double, double) State
ctypedef (double, double, double, double, double, double, double, double, double, double, double) Trial

cdef double A21, A31, A32, A41, A42, A43, A51, A52, A53, A54, A61, A62, A63, A64, A65
cdef double B1, B3, B4, B5, B6, E1, E3, E4, E5, E6, E7

cdef class System:
    cpdef State derivatives(self, double y0, double y1, double y2, double y3, double y4)

cdef class DormandPrince:
    cdef public double rtol
    cdef public tuple atol
    cdef public long max_steps
    cdef public double h

    @cython.locals(y0=cython.double, y1=cython.double, y2=cython.double, y3=cython.double, y4=cython.double,
                   z0=cython.double, z1=cython.double, z2=cython.double, z3=cython.double, z4=cython.double,
                   k10=cython.double, k11=cython.double, k12=cython.double, k13=cython.double, k14=cython.double,
                   k70=cython.double, k71=cython.double, k72=cython.double, k73=cython.double, k74=cython.double,
                   t=cython.double, h=cython.double, err=cython.double, last=cython.bint)
    cpdef tuple integrate(self, System f, tuple y, double span)

    @cython.locals(k20=cython.double, k21=cython.double, k22=cython.double, k23=cython.double, k24=cython.double,
                   k30=cython.double, k31=cython.double, k32=cython.double, k33=cython.double, k34=cython.double,
                   k40=cython.double, k41=cython.double, k42=cython.double, k43=cython.double, k44=cython.double,
                   k50=cython.double, k51=cython.double, k52=cython.double, k53=cython.double, k54=cython.double,
                   k60=cython.double, k61=cython.double, k62=cython.double, k63=cython.double, k64=cython.double,
                   k70=cython.double, k71=cython.double, k72=cython.double, k73=cython.double, k74=cython.double,
                   z0=cython.double, z1=cython.double, z2=cython.double, z3=cython.double, z4=cython.double,
                   w0=cython.double, w1=cython.double, w2=cython.double, w3=cython.double, w4=cython.double,
                   a0=cython.double, a1=cython.double, a2=cython.double, a3=cython.double, a4=cython.double,
                   r=cython.double, err=cython.double)
    cdef Trial _trial(self, System f, double h, double y0, double y1, double y2, double y3, double y4,
                      double k10, double k11, double k12, double k13, double k14)
