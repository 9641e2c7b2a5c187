/* Parsing a rocket data block (the native FMU's resource files, the library's summary flights):
 * see rkdata.h and core/blob.py (LAYOUT) for the format. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "rkdata.h"

#define MAGIC "RKFMUDAT"
#define END "RKFMUEND"
/* version 1: the point mass; version 2: with the attitude block (core/blob.py writes 1 for a model
 * without attitude, so those blocks stay as they were) */
#define VERSION 1u
#define VERSION_ATTITUDE 2u
#define VERSION_AIRBRAKES 3u
/* limits that no real rocket reaches: a corrupted count fails here, not in malloc */
#define MAX_COUNT 10000000u

typedef struct {
    const unsigned char *p, *end;
    int bad;
    const char *what;
} Rd;

static uint32_t u32(Rd *r, const char *what)
{
    uint32_t v;
    if (r->bad) return 0;
    if (r->end - r->p < 4) { r->bad = 1; r->what = what; return 0; }
    v = (uint32_t)r->p[0] | ((uint32_t)r->p[1] << 8) | ((uint32_t)r->p[2] << 16) | ((uint32_t)r->p[3] << 24);
    r->p += 4;
    if (v > MAX_COUNT) { r->bad = 1; r->what = what; return 0; }
    return v;
}

static double f64(Rd *r, const char *what)
{
    uint64_t b = 0;
    double v;
    int i;
    if (r->bad) return 0.0;
    if (r->end - r->p < 8) { r->bad = 1; r->what = what; return 0.0; }
    for (i = 7; i >= 0; i--) b = (b << 8) | r->p[i];
    r->p += 8;
    memcpy(&v, &b, sizeof v);
    return v;
}

/* n doubles into a new array owned by the block list */
typedef struct Chunk {
    struct Chunk *next;
    double v[1];
} Chunk;

static double *arr(Rd *r, uint32_t n, Chunk **chunks, const char *what)
{
    Chunk *c;
    uint32_t i;
    if (r->bad) return NULL;
    if ((size_t)(r->end - r->p) / 8 < n) { r->bad = 1; r->what = what; return NULL; }
    c = malloc(sizeof(Chunk) + sizeof(double) * (n ? n : 1));
    if (!c) { r->bad = 1; r->what = "memory"; return NULL; }
    c->next = *chunks;
    *chunks = c;
    for (i = 0; i < n; i++) c->v[i] = f64(r, what);
    return c->v;
}

static void free_chunks(Chunk *c)
{
    while (c) {
        Chunk *n = c->next;
        free(c);
        c = n;
    }
}

typedef struct {
    Chunk *chunks;
    RkSegment *seg;
    RkDragTable *drag;
} Block;

void rk_data_free(RkRocketData *d)
{
    if (!d) return;
    if (d->block) {
        Block *b = d->block;
        free_chunks(b->chunks);
        free(b->seg);
        free(b->drag);
        free(b);
    }
    free(d);
}

static int increasing(const double *x, int n)
{
    int i;
    for (i = 0; i < n; i++) if (!isfinite(x[i]) || (i && !(x[i] > x[i - 1]))) return 0;
    return 1;
}

RkRocketData *rk_data_parse(const unsigned char *buf, size_t size, const char *path, char *err, size_t errlen)
{
    Rd r;
    RkRocketData *d = NULL;
    Block *b = NULL;
    RkModel *m;
    uint32_t i, j, n, version;
    double c[11];
    r.p = buf; r.end = buf + size; r.bad = 0; r.what = "";
    if (size < 12 || memcmp(buf, MAGIC, 8) != 0) {
        snprintf(err, errlen, "%s is not a rocketfmu rocket data file", path);
        return NULL;
    }
    r.p += 8;
    if ((version = u32(&r, "version")) != VERSION && version != VERSION_ATTITUDE && version != VERSION_AIRBRAKES) {
        snprintf(err, errlen, "%s: rocket data version %u, this FMU reads versions %u to %u", path,
                 (unsigned)version, VERSION, VERSION_AIRBRAKES);
        return NULL;
    }
    d = calloc(1, sizeof *d);
    b = calloc(1, sizeof *b);
    if (!d || !b) { free(d); free(b); snprintf(err, errlen, "out of memory"); return NULL; }
    d->block = b;
    m = &d->model;
    for (i = 0; i < 11; i++) c[i] = f64(&r, "constants");
    m->k.G0 = c[0]; m->k.RE = c[1]; m->k.R0 = c[2]; m->k.T0 = c[3]; m->k.INV_T0 = c[4]; m->k.P0_RHO = c[5];
    m->k.A_K = c[6]; m->k.TROPO_EXP = c[7]; m->k.G_OVER_R = c[8]; m->k.RHO_K = c[9]; m->k.V_HOLD = c[10];
    n = u32(&r, "layers");
    if (!r.bad && (n < 1 || n > 16)) { r.bad = 1; r.what = "layer count"; }
    m->k.nlayers = (int)n;
    for (i = 0; i < n && !r.bad; i++) {
        m->k.lhb[i] = f64(&r, "layers"); m->k.llb[i] = f64(&r, "layers"); m->k.ltb[i] = f64(&r, "layers");
        m->k.lpb[i] = f64(&r, "layers"); m->k.lexpo[i] = f64(&r, "layers");
    }
    n = u32(&r, "tableaux");
    if (!r.bad && n != 3) { r.bad = 1; r.what = "tableau count"; }
    for (i = 0; i < n && !r.bad; i++) {
        RkTableau *t = &m->k.tab[i];
        uint32_t s = u32(&r, "tableau"), ne;
        if (!r.bad && (s < 1 || s > RK_MAXS)) { r.bad = 1; r.what = "tableau stages"; break; }
        t->s = (int)s;
        t->fsal = (int)u32(&r, "tableau");
        t->has_e = (int)u32(&r, "tableau");
        for (j = 0; j < s * s; j++) t->a[j / s][j % s] = f64(&r, "tableau A");
        for (j = 0; j < s; j++) t->b[j] = f64(&r, "tableau B");
        for (j = 0; j < s; j++) t->c[j] = f64(&r, "tableau C");
        ne = u32(&r, "tableau E");
        if (!r.bad && ne > RK_MAXS + 1) { r.bad = 1; r.what = "tableau E"; break; }
        for (j = 0; j < ne; j++) t->e[j] = f64(&r, "tableau E");
        rk_tableau_prepare(t);
        t->set = 1;
    }
    m->angle_deg = f64(&r, "launch"); m->heading_deg = f64(&r, "launch"); m->rail_length_m = f64(&r, "launch");
    m->structure_length_m = f64(&r, "launch"); m->site_m = f64(&r, "launch"); m->cd_scale = f64(&r, "launch");
    m->thrust_scale = f64(&r, "launch"); m->wind_along = f64(&r, "launch"); m->wind_east = f64(&r, "launch");
    m->wind_north = f64(&r, "launch"); m->rod_radius_m = f64(&r, "launch"); m->rod_modulus_pa = f64(&r, "launch");
    m->liftoff_mass_kg = f64(&r, "launch");
    m->drag_on = (int)u32(&r, "launch"); m->const_g = (int)u32(&r, "launch"); m->thrust_air = (int)u32(&r, "launch");
    n = u32(&r, "drag tables");
    if (!r.bad && n < 1) { r.bad = 1; r.what = "drag table count"; }
    if (!r.bad && !(b->drag = calloc(n, sizeof *b->drag))) { r.bad = 1; r.what = "memory"; }
    m->ndrag = (int)n;
    for (i = 0; i < n && !r.bad; i++) {
        RkDragTable *t = &b->drag[i];
        uint32_t nm = u32(&r, "drag table"), nz = u32(&r, "drag table"), rows = nz ? nz : 1;
        if (!r.bad && (nm < 1 || (uint64_t)nm * rows > MAX_COUNT)) { r.bad = 1; r.what = "drag table size"; break; }
        t->nm = (int)nm; t->nz = (int)nz;
        t->mach = arr(&r, nm, &b->chunks, "drag Mach");
        t->alt = arr(&r, nz, &b->chunks, "drag altitudes");
        t->cd = arr(&r, nm * rows, &b->chunks, "drag Cd");
        if (!r.bad && (!increasing(t->mach, t->nm) || !increasing(t->alt, t->nz))) { r.bad = 1; r.what = "drag table knots"; }
    }
    n = u32(&r, "segments");
    if (!r.bad && n < 1) { r.bad = 1; r.what = "segment count"; }
    if (!r.bad && !(b->seg = calloc(n, sizeof *b->seg))) { r.bad = 1; r.what = "memory"; }
    m->nseg = (int)n;
    for (i = 0; i < n && !r.bad; i++) {
        RkSegment *s = &b->seg[i];
        uint32_t ns, nm;
        s->kind = (int)u32(&r, "segment"); s->stage = (int)u32(&r, "segment"); s->drag = (int)u32(&r, "segment");
        ns = u32(&r, "segment events");
        if (!r.bad && (s->kind > RK_SEG_FINAL || s->drag >= m->ndrag || ns > 4 || s->stage < 1)) {
            r.bad = 1; r.what = "segment"; break;
        }
        s->nstart = (int)ns;
        for (j = 0; j < ns; j++) {
            s->start_events[j] = (int)u32(&r, "segment events");
            if (!r.bad && s->start_events[j] >= RK_EV_COUNT) { r.bad = 1; r.what = "segment event"; }
        }
        s->t_start = f64(&r, "segment"); s->t_end = f64(&r, "segment"); s->area = f64(&r, "segment");
        s->mass_start = f64(&r, "segment"); s->t_ig = f64(&r, "segment"); s->ppi = f64(&r, "segment");
        nm = u32(&r, "thrust curve");
        s->nm = (int)nm;
        s->mt = arr(&r, nm, &b->chunks, "thrust curve");
        s->mf = arr(&r, nm, &b->chunks, "thrust curve");
        s->nk = (int)u32(&r, "knots");
        s->knots = arr(&r, (uint32_t)s->nk, &b->chunks, "knots");
        if (!r.bad && (!(s->mass_start > 0.0) || !(s->t_end > s->t_start) || !increasing(s->mt, s->nm)
                       || !increasing(s->knots, s->nk))) {
            r.bad = 1; r.what = "segment values";
        }
    }
    m->seg = b->seg;
    m->drag = b->drag;
    m->has_air = (int)u32(&r, "air");
    if (!r.bad && m->has_air) {
        RkAirTable *a = &m->air;
        uint32_t na = u32(&r, "air rows");
        if (!r.bad && na < 2) { r.bad = 1; r.what = "air rows"; }
        a->n = (int)na;
        a->z0 = f64(&r, "air"); a->dz = f64(&r, "air"); a->ratio = f64(&r, "air");
        if (!r.bad && !(a->dz > 0.0)) { r.bad = 1; r.what = "air spacing"; }
        a->rho = arr(&r, na, &b->chunks, "air density");
        a->a = arr(&r, na, &b->chunks, "air sound speed");
        a->temp = arr(&r, na, &b->chunks, "air temperature");
        a->pres = arr(&r, na, &b->chunks, "air pressure");
        a->we = arr(&r, na, &b->chunks, "air wind");
        a->wn = arr(&r, na, &b->chunks, "air wind");
    }
    if (!r.bad && version >= VERSION_ATTITUDE) {
        n = u32(&r, "attitude");
        if (!r.bad && n > 1) { r.bad = 1; r.what = "attitude flag"; }
        m->has_att = !r.bad && n == 1;
    }
    if (m->has_att) {
        /* Attitude.params(): Mach knots, S0, S1, S2 on them, then A_ref, m_dry, m_dry x_dry, J_dry,
         * x_prop, k_prop + x_prop^2 */
        uint32_t na = u32(&r, "attitude knots");
        double v[6];
        if (!r.bad && na < 1) { r.bad = 1; r.what = "attitude knots"; }
        m->att_n = (int)na;
        m->att_mach = arr(&r, na, &b->chunks, "attitude Mach");
        m->att_s0 = arr(&r, na, &b->chunks, "attitude S0");
        m->att_s1 = arr(&r, na, &b->chunks, "attitude S1");
        m->att_s2 = arr(&r, na, &b->chunks, "attitude S2");
        for (i = 0; i < 6; i++) v[i] = f64(&r, "attitude");
        m->att_aref = v[0]; m->att_md = v[1]; m->att_m1d = v[2]; m->att_jd = v[3]; m->att_xp = v[4]; m->att_kp = v[5];
        if (!r.bad) {
            int ok = increasing(m->att_mach, m->att_n) && v[0] > 0.0 && v[1] > 0.0;
            for (i = 0; i < 6; i++) ok = ok && isfinite(v[i]);
            for (i = 0; i < na; i++)
                ok = ok && isfinite(m->att_s0[i]) && isfinite(m->att_s1[i]) && isfinite(m->att_s2[i]);
            if (!ok) { r.bad = 1; r.what = "attitude values"; }
        }
    }
    if (!r.bad && version == VERSION_AIRBRAKES) {
        /* core.model.AirbrakeDrag: level knots, Mach knots, Cd rows (level-major), A_brake m^2, override */
        uint32_t nl = u32(&r, "air brakes"), nb = u32(&r, "air brakes");
        if (!r.bad && (nl < 1 || nb < 1 || nl > 4096 || nb > 4096)) { r.bad = 1; r.what = "air-brake table size"; }
        m->brake_nl = (int)nl;
        m->brake_nm = (int)nb;
        m->brake_levels = arr(&r, nl, &b->chunks, "air-brake levels");
        m->brake_mach = arr(&r, nb, &b->chunks, "air-brake Mach");
        m->brake_cd = arr(&r, nl * nb, &b->chunks, "air-brake Cd");
        m->brake_area = f64(&r, "air brakes");
        n = u32(&r, "air brakes");
        if (!r.bad) {
            int ok = increasing(m->brake_levels, m->brake_nl) && increasing(m->brake_mach, m->brake_nm)
                     && m->brake_area > 0.0 && isfinite(m->brake_area) && n <= 1;
            for (i = 0; ok && i < nl * nb; i++) ok = isfinite(m->brake_cd[i]);
            if (!ok) { r.bad = 1; r.what = "air-brake values"; }
        }
        m->brake_override = (int)n;
        m->has_brake = !r.bad;
    }
    n = u32(&r, "name");
    if (!r.bad) {
        size_t k = n < sizeof d->name - 1 ? n : sizeof d->name - 1;
        if ((size_t)(r.end - r.p) < n) { r.bad = 1; r.what = "name"; }
        else { memcpy(d->name, r.p, k); d->name[k] = 0; r.p += n; }
    }
    if (!r.bad && (r.end - r.p != 8 || memcmp(r.p, END, 8) != 0)) { r.bad = 1; r.what = "end marker"; }
    if (r.bad) {
        snprintf(err, errlen, "%s: rocket data damaged or truncated (at: %s)", path, r.what);
        rk_data_free(d);
        return NULL;
    }
    return d;
}
