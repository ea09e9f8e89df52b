/*
 * Private to pdecore/lid: the parameters' defaults and the masks' window. Not installed;
 * names carry the pde_lid__ prefix.
 */
#ifndef PDECORE_LID_INTERNAL_H
#define PDECORE_LID_INTERNAL_H

#include "pdecore/lid.h"
#include "pdecore/grid.h"
#include "pdecore/pdmath.h"

/* The parameters with every default filled in; 0 or PDE_EINVAL. */
int pde_lid__resolve(const pde_lid_params *p, pde_lid_params *out);

/* The margin's vertex box grown by pad + 1 and clipped to the w x h image. */
void pde_lid__window(const pde_lid_box *margin, int pad, int w, int h, pde_lid_box *b);

#endif /* PDECORE_LID_INTERNAL_H */
