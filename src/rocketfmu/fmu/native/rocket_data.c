/* Reading a rocket resource file (*.rkd) of the native FMU: the file's bytes, parsed by the core's
 * rkdata.c (the format: core/blob.py). */
#include <stdio.h>
#include <stdlib.h>
#include "rocket_data.h"
#include "resources.h"

RkRocketData *rk_data_load(const char *path, char *err, size_t errlen)
{
    FILE *fp;
    long size;
    unsigned char *buf = NULL;
    RkRocketData *d;
    fp = rk_fopen(path, "rb");
    if (!fp) { snprintf(err, errlen, "cannot open rocket data %s", path); return NULL; }
    if (fseek(fp, 0, SEEK_END) != 0 || (size = ftell(fp)) < 0 || fseek(fp, 0, SEEK_SET) != 0) {
        fclose(fp);
        snprintf(err, errlen, "cannot read rocket data %s", path);
        return NULL;
    }
    buf = malloc((size_t)size + 1);
    if (!buf || fread(buf, 1, (size_t)size, fp) != (size_t)size) {
        fclose(fp);
        free(buf);
        snprintf(err, errlen, "cannot read rocket data %s", path);
        return NULL;
    }
    fclose(fp);
    d = rk_data_parse(buf, (size_t)size, path, err, errlen);
    free(buf);
    return d;
}
