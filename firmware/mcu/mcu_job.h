/*
 * The job a microcontroller measurement reads (firmware/mcu/): written on the host by
 * mcu_job.c from a capture directory, read on the target by measure_mcu.c through
 * semihosting. Text, one record per line, numbers in C's strtod syntax:
 *
 *   woundscan-mcu-job 1
 *   sensor W H BITS                       the camera: pixels, bit depth 8..16
 *   camera W H FX FY CX CY K1 K2 P1 P2 K3 the camera's lens (pdecore/camera.h)
 *   projector W H FX FY CX CY K1 K2 P1 P2 K3
 *   R R0 .. R8                            projector_from_camera rotation, row-major
 *   t T0 T1 T2                            and translation, mm
 *   frame KIND AXIS BIT INV PERIOD STEPS STEP PATH   one per frame in capture order:
 *                                         the pde_pattern's fields, then the frame's
 *                                         binary PGM (the rest of the line)
 *   outline X Y                           one per margin vertex, image coordinates
 *   host AREA VOLUME MAX_DEPTH            the host's figures, mm^2, mm^3, mm
 *   end
 */
#ifndef WOUNDSCAN_MCU_JOB_H
#define WOUNDSCAN_MCU_JOB_H

#define MCU_JOB_MAGIC "woundscan-mcu-job 1"
#define MCU_JOB_MAX_FRAMES 64      /* frames of a job */
#define MCU_JOB_MAX_PATH 192       /* bytes of a frame's path, the NUL included */
#define MCU_JOB_MAX_OUTLINE 1024   /* margin vertices */
#define MCU_JOB_MAX_LINE 512       /* bytes of a line, the newline included */

#endif
