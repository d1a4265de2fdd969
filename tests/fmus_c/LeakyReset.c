/* Accumulator.c with a deliberately incomplete fmi2Reset: the state x survives it (tests only). */
#define INCOMPLETE_RESET
#include "Accumulator.c"
