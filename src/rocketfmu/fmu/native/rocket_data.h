/* Reading a rocket resource file (*.rkd) into the stepper's RkModel (core/native/rkdata.h). */
#ifndef RK_ROCKET_DATA_H
#define RK_ROCKET_DATA_H

#include <stddef.h>
#include "rkdata.h"

/* Reads path; NULL with a one-line reason in err when the file is missing, unreadable or malformed. */
RkRocketData *rk_data_load(const char *path, char *err, size_t errlen);

#endif
