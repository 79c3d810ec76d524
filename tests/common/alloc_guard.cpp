// The allocation-guard definitions as a source file, for test executables built from several
// sources that would rather list this file than invoke the macro (tests/common/alloc_guard.hpp).
#include "common/alloc_guard.hpp"

TELEMAND_DEFINE_ALLOC_GUARD();
