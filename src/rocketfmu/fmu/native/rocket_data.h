/* Reading a rocket resource file (*.rkd, written by rocketdata.py) into the stepper's RkModel. */
#ifndef RK_ROCKET_DATA_H
#define RK_ROCKET_DATA_H

#include <stddef.h>
#include "rkflight.h"

/* The model and the memory it lives in (one block: freed by rk_data_free). */
typedef struct {
    RkModel model;
    char name[256];
    void *block;
} RkRocketData;

/* Reads path; NULL with a one-line reason in err when the file is missing, unreadable, truncated,
 * of another version or malformed (every count and table is checked before use). */
RkRocketData *rk_data_load(const char *path, char *err, size_t errlen);
void rk_data_free(RkRocketData *d);

#endif
