// ctest-label: open
/* Label "open": the hydrostatic tank's per-particle pressure bound, not met
 * yet (docs/physics-notes.md; worst particle 4.9 %, 5.0 % from the lattice, against the 2 % asked).
 * The same run as test_hydrostatic.c, whose other checks are in the suite. */
#define HYDROSTATIC_OPEN 1
#include "test_hydrostatic.c"
