/* Per-sphere outputs of the force kernel (forces.cu), allocated by set_solids (solids.cu): force, pressure
 * part, viscous part, torque, coupling force, coupling torque (3 each, msc_reduction in backend.h). */
#ifndef MSC_CUDA_FORCES_CUH
#define MSC_CUDA_FORCES_CUH

#define MSC_CU_SPHERE_OUT 18

#endif
