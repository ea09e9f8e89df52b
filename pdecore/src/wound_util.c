/*
 * Small helpers for pdecore/wound (the dense algebra is pdecore/linalg's).
 */
#include "wound_internal.h"

