/* A rocket data block (core/blob.py writes it) parsed into the stepper's RkModel: the native FMU's
 * resource files and the library's summary flights read the same bytes. */
#ifndef RKDATA_H
#define RKDATA_H

#include <stddef.h>
#include "rkflight.h"

/* The model and the memory it lives in (freed by rk_data_free). */
typedef struct {
    RkModel model;
    char name[256];
    void *block;
} RkRocketData;

/* Parses size bytes; NULL with a one-line reason in err (naming path, the source's label) when they
 * are truncated, of another version or malformed (every count and table is checked before use). */
RkRocketData *rk_data_parse(const unsigned char *buf, size_t size, const char *path, char *err, size_t errlen);
void rk_data_free(RkRocketData *d);

#endif
