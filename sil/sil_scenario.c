/*
 * sil_scenario.c - desired trajectories: sine, square, step, CSV file.
 */
#define _POSIX_C_SOURCE 200809L   /* getline */
#include "sil_scenario.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* "No edge" value of sil_scenario_time_since_edge, s. */
static const double NO_EDGE_S = (double)INFINITY;

/* Longest CSV line accepted, characters. */
#define LINE_MAX_CHARS 1024

static void set_err(char *err, size_t err_len, const char *fmt, ...)
{
    if (err == NULL || err_len == 0) {
        return;
    }
    va_list ap;
    va_start(ap, fmt);
    (void)vsnprintf(err, err_len, fmt, ap);
    va_end(ap);
}

void sil_scenario_free(sil_scenario_t *sc)
{
    if (sc == NULL) {
        return;
    }
    free(sc->t_s);
    free(sc->vd_m_per_s);
    free(sc->vd_dot_m_per_s2);
    memset(sc, 0, sizeof(*sc));
    sc->kind = SIL_SCENARIO_NONE;
    sc->t_s = NULL;
    sc->vd_m_per_s = NULL;
    sc->vd_dot_m_per_s2 = NULL;
}

/* Parse one finite double occupying all of [s, s+len) apart from spaces and
 * tabs. Returns true on success. */
static bool parse_double(const char *s, size_t len, double *out)
{
    char buf[128];
    while (len > 0 && (*s == ' ' || *s == '\t')) {
        s++;
        len--;
    }
    while (len > 0 && (s[len - 1] == ' ' || s[len - 1] == '\t')) {
        len--;
    }
    if (len == 0 || len >= sizeof(buf)) {
        return false;
    }
    memcpy(buf, s, len);
    buf[len] = '\0';
    char *end = NULL;
    errno = 0;
    const double v = strtod(buf, &end);
    if (end != buf + len || errno == ERANGE || !isfinite(v)) {
        return false;
    }
    *out = v;
    return true;
}

/* Parse the ":A[:B]" tail of a built-in spec into up to two doubles.
 * Returns the number of fields given (0..2) or -1 on error. */
static int parse_params(const char *tail, double out[2], char *err, size_t err_len,
                        const char *spec)
{
    int n = 0;
    if (*tail == '\0') {
        return 0;
    }
    if (*tail != ':') {
        set_err(err, err_len, "scenario '%s': unknown kind", spec);
        return -1;
    }
    const char *p = tail + 1;
    for (;;) {
        const char *colon = strchr(p, ':');
        const size_t len = colon != NULL ? (size_t)(colon - p) : strlen(p);
        if (n >= 2) {
            set_err(err, err_len, "scenario '%s': too many parameters (at most 2)", spec);
            return -1;
        }
        if (!parse_double(p, len, &out[n])) {
            set_err(err, err_len, "scenario '%s': parameter %d is not a finite number",
                    spec, n + 1);
            return -1;
        }
        n++;
        if (colon == NULL) {
            break;
        }
        p = colon + 1;
    }
    return n;
}

/* Split a CSV line into up to 4 numeric fields. Returns the field count, or
 * -1 (with *bad_col set, 1-based) when a field is not a finite number. More
 * than 3 fields also returns their count so the caller can reject it. */
static int split_row(const char *line, double vals[3], int *bad_col)
{
    int n = 0;
    const char *p = line;
    for (;;) {
        const char *comma = strchr(p, ',');
        const size_t len = comma != NULL ? (size_t)(comma - p) : strlen(p);
        if (n < 3) {
            if (!parse_double(p, len, &vals[n])) {
                *bad_col = n + 1;
                return -1;
            }
        }
        n++;
        if (comma == NULL) {
            break;
        }
        p = comma + 1;
    }
    return n;
}

/* Strip a trailing newline / carriage return; true if the line is blank. */
static bool chomp_is_blank(char *line)
{
    size_t len = strlen(line);
    while (len > 0 && (line[len - 1] == '\n' || line[len - 1] == '\r')) {
        line[--len] = '\0';
    }
    for (size_t i = 0; i < len; i++) {
        if (line[i] != ' ' && line[i] != '\t') {
            return false;
        }
    }
    return true;
}

/* Append one row to growable arrays. */
static int push_row(sil_scenario_t *sc, size_t *cap, const double vals[3], bool has_dot)
{
    if (sc->n == *cap) {
        const size_t ncap = *cap == 0 ? 64 : *cap * 2;
        double *t = realloc(sc->t_s, ncap * sizeof(double));
        if (t == NULL) {
            return -1;
        }
        sc->t_s = t;
        double *v = realloc(sc->vd_m_per_s, ncap * sizeof(double));
        if (v == NULL) {
            return -1;
        }
        sc->vd_m_per_s = v;
        if (has_dot) {
            double *d = realloc(sc->vd_dot_m_per_s2, ncap * sizeof(double));
            if (d == NULL) {
                return -1;
            }
            sc->vd_dot_m_per_s2 = d;
        }
        *cap = ncap;
    }
    sc->t_s[sc->n] = vals[0];
    sc->vd_m_per_s[sc->n] = vals[1];
    if (has_dot) {
        sc->vd_dot_m_per_s2[sc->n] = vals[2];
    }
    sc->n++;
    return 0;
}

/* Read the CSV rows of fp (named path in messages) into sc (empty on
 * entry): t,vd[,vd_dot] (SIL_SCENARIO_FILE) or t,f (SIL_SCENARIO_FORCE). */
static int load_stream(FILE *fp, const char *path, sil_scenario_kind_t kind, sil_scenario_t *sc,
                       char *err, size_t err_len)
{
    const bool force = kind == SIL_SCENARIO_FORCE;
    const char *cols = force ? "t,f" : "t,vd[,vd_dot]";
    char *line = NULL;
    size_t line_cap = 0;
    unsigned long lineno = 0;
    int ncols = 0;
    size_t cap = 0;
    bool header_seen = false;
    int rc = 0;
    sc->kind = kind;

    ssize_t got = 0;
    while ((got = getline(&line, &line_cap, fp)) >= 0) {
        lineno++;
        const size_t len = (size_t)got;
        if (len > LINE_MAX_CHARS + 1u) {
            set_err(err, err_len, "%s:%lu: line longer than %d characters",
                    path, lineno, LINE_MAX_CHARS);
            rc = -1;
            break;
        }
        const char *nul = memchr(line, '\0', len);
        if (nul != NULL) {
            /* C string functions would silently drop the rest of the line */
            set_err(err, err_len, "%s:%lu: NUL byte at column %lu", path, lineno,
                    (unsigned long)(nul - line) + 1ul);
            rc = -1;
            break;
        }
        const bool blank = chomp_is_blank(line);
        double vals[3] = { 0.0, 0.0, 0.0 };
        int bad_col = 0;
        if (!header_seen) {
            if (blank) {
                set_err(err, err_len, "%s:%lu: expected a header line (%s)",
                        path, lineno, cols);
                rc = -1;
                break;
            }
            if (split_row(line, vals, &bad_col) >= 2) {
                set_err(err, err_len,
                        "%s:%lu: expected a header line (%s), found numbers",
                        path, lineno, cols);
                rc = -1;
                break;
            }
            header_seen = true;
            continue;
        }
        if (blank) {
            continue;
        }
        const int n = split_row(line, vals, &bad_col);
        if (n < 0) {
            set_err(err, err_len, "%s:%lu: bad number in column %d", path, lineno, bad_col);
            rc = -1;
            break;
        }
        if (n < 2 || n > (force ? 2 : 3)) {
            set_err(err, err_len, "%s:%lu: expected %s columns (%s), found %d",
                    path, lineno, force ? "2" : "2 or 3", cols, n);
            rc = -1;
            break;
        }
        if (ncols == 0) {
            ncols = n;
        } else if (n != ncols) {
            set_err(err, err_len, "%s:%lu: expected %d columns like the first row, found %d",
                    path, lineno, ncols, n);
            rc = -1;
            break;
        }
        if (sc->n > 0 && !(vals[0] > sc->t_s[sc->n - 1])) {
            set_err(err, err_len, "%s:%lu: t = %.17g is not greater than the previous t = %.17g",
                    path, lineno, vals[0], sc->t_s[sc->n - 1]);
            rc = -1;
            break;
        }
        if (push_row(sc, &cap, vals, ncols == 3) != 0) {
            set_err(err, err_len, "%s:%lu: out of memory", path, lineno);
            rc = -1;
            break;
        }
    }
    if (rc == 0 && ferror(fp)) {
        set_err(err, err_len, "%s: read error", path);
        rc = -1;
    }
    if (rc == 0 && !header_seen) {
        set_err(err, err_len, "%s: empty file (expected a header line and data rows)", path);
        rc = -1;
    }
    if (rc == 0 && sc->n == 0) {
        set_err(err, err_len, "%s: no data rows after the header", path);
        rc = -1;
    }
    free(line);
    return rc;
}

static int load_file(const char *path, sil_scenario_kind_t kind, sil_scenario_t *sc, char *err,
                     size_t err_len)
{
    if (*path == '\0') {
        set_err(err, err_len, "scenario '%s:': missing path",
                (kind == SIL_SCENARIO_FORCE) ? "force" : "file");
        return -1;
    }
    FILE *fp = fopen(path, "r");
    if (fp == NULL) {
        set_err(err, err_len, "%s: cannot open: %s", path, strerror(errno));
        return -1;
    }
    const int rc = load_stream(fp, path, kind, sc, err, err_len);
    (void)fclose(fp);
    return rc;
}

int sil_scenario_parse_stream(FILE *fp, const char *name, sil_scenario_t *sc, char *err,
                              size_t err_len)
{
    sil_scenario_free(sc);
    const int rc = load_stream(fp, name, SIL_SCENARIO_FILE, sc, err, err_len);
    if (rc != 0) {
        sil_scenario_free(sc);
    }
    return rc;
}

int sil_scenario_parse(const char *spec, sil_scenario_t *sc, char *err, size_t err_len)
{
    if (err != NULL && err_len > 0) {
        err[0] = '\0';
    }
    if (sc == NULL) {
        set_err(err, err_len, "scenario: no output object");
        return -1;
    }
    sil_scenario_free(sc);
    if (spec == NULL) {
        set_err(err, err_len, "scenario: no spec given");
        return -1;
    }
    double par[2] = { 0.0, 0.0 };
    int np;
    int rc = 0;
    if (strncmp(spec, "file:", 5) == 0) {
        rc = load_file(spec + 5, SIL_SCENARIO_FILE, sc, err, err_len);
    } else if (strncmp(spec, "force:", 6) == 0) {
        rc = load_file(spec + 6, SIL_SCENARIO_FORCE, sc, err, err_len);
    } else if (strncmp(spec, "sine", 4) == 0) {
        np = parse_params(spec + 4, par, err, err_len, spec);
        sc->kind = SIL_SCENARIO_SINE;
        sc->amp_m_per_s = np >= 1 ? par[0] : 10.0;
        sc->omega_rad_per_s = np >= 2 ? par[1] : 10.0;
        if (np < 0) {
            rc = -1;
        } else if (!(sc->omega_rad_per_s > 0.0)) {
            set_err(err, err_len, "scenario '%s': OMEGA must be > 0 rad/s", spec);
            rc = -1;
        }
    } else if (strncmp(spec, "square", 6) == 0) {
        np = parse_params(spec + 6, par, err, err_len, spec);
        sc->kind = SIL_SCENARIO_SQUARE;
        sc->amp_m_per_s = np >= 1 ? par[0] : 10.0;
        sc->period_s = np >= 2 ? par[1] : 2.0;
        if (np < 0) {
            rc = -1;
        } else if (!(sc->period_s > 0.0)) {
            set_err(err, err_len, "scenario '%s': PERIOD must be > 0 s", spec);
            rc = -1;
        }
    } else if (strncmp(spec, "step", 4) == 0) {
        np = parse_params(spec + 4, par, err, err_len, spec);
        sc->kind = SIL_SCENARIO_STEP;
        sc->amp_m_per_s = np >= 1 ? par[0] : 1.0;
        sc->t0_s = np >= 2 ? par[1] : 0.5;
        if (np < 0) {
            rc = -1;
        }
    } else {
        set_err(err, err_len,
                "scenario '%s': unknown kind (expected sine, square, step, file:PATH or "
                "force:PATH)",
                spec);
        rc = -1;
    }
    if (rc != 0) {
        sil_scenario_free(sc);
    }
    return rc;
}

/* Index i of the segment [t[i], t[i+1]] holding t (t[0] <= t <= t[n-1]). */
static size_t find_segment(const sil_scenario_t *sc, double t_s)
{
    size_t lo = 0;
    size_t hi = sc->n - 1;
    while (hi - lo > 1) {
        const size_t mid = lo + (hi - lo) / 2;
        if (sc->t_s[mid] <= t_s) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

/* File trajectory: linear interpolation, ends held with zero slope. */
static void eval_file(const sil_scenario_t *sc, double t_s, double *vd, double *vd_dot)
{
    const size_t last = sc->n - 1;
    if (sc->n == 1 || t_s < sc->t_s[0] || t_s > sc->t_s[last]) {
        const size_t i = (sc->n == 1 || t_s < sc->t_s[0]) ? 0 : last;
        *vd = sc->vd_m_per_s[i];
        *vd_dot = 0.0;
        return;
    }
    const size_t i = find_segment(sc, t_s);
    const double dt = sc->t_s[i + 1] - sc->t_s[i];
    const double r = (t_s - sc->t_s[i]) / dt;
    const double v0 = sc->vd_m_per_s[i];
    const double v1 = sc->vd_m_per_s[i + 1];
    *vd = v0 + r * (v1 - v0);
    if (sc->vd_dot_m_per_s2 != NULL) {
        const double d0 = sc->vd_dot_m_per_s2[i];
        const double d1 = sc->vd_dot_m_per_s2[i + 1];
        *vd_dot = d0 + r * (d1 - d0);
    } else {
        *vd_dot = (v1 - v0) / dt;
    }
}

int sil_scenario_is_force(const sil_scenario_t *sc)
{
    return sc != NULL && sc->kind == SIL_SCENARIO_FORCE;
}

void sil_scenario_eval(const sil_scenario_t *sc, double t_s, double *vd, double *vd_dot)
{
    double v = 0.0;
    double d = 0.0;
    if (sc != NULL) {
        switch (sc->kind) {
        case SIL_SCENARIO_SINE:
            v = sc->amp_m_per_s * sin(sc->omega_rad_per_s * t_s);
            d = sc->amp_m_per_s * sc->omega_rad_per_s * cos(sc->omega_rad_per_s * t_s);
            break;
        case SIL_SCENARIO_SQUARE: {
            const double ph = t_s - sc->period_s * floor(t_s / sc->period_s);
            v = ph < 0.5 * sc->period_s ? sc->amp_m_per_s : -sc->amp_m_per_s;
            break;
        }
        case SIL_SCENARIO_STEP:
            v = t_s >= sc->t0_s ? sc->amp_m_per_s : 0.0;
            break;
        case SIL_SCENARIO_FILE:
        case SIL_SCENARIO_FORCE:
            if (sc->n > 0) {
                eval_file(sc, t_s, &v, &d);
            }
            break;
        case SIL_SCENARIO_NONE:
        default:
            break;
        }
    }
    if (vd != NULL) {
        *vd = v;
    }
    if (vd_dot != NULL) {
        *vd_dot = d;
    }
}

void sil_scenario_bounds(const sil_scenario_t *sc, double *vd_max, double *vd_dot_max)
{
    double v = 0.0;
    double d = 0.0;
    switch (sc->kind) {
    case SIL_SCENARIO_SINE:
        v = fabs(sc->amp_m_per_s);
        d = fabs(sc->amp_m_per_s * sc->omega_rad_per_s);
        break;
    case SIL_SCENARIO_SQUARE:
    case SIL_SCENARIO_STEP:
        v = fabs(sc->amp_m_per_s);
        break;
    case SIL_SCENARIO_FILE:
    case SIL_SCENARIO_FORCE:
        /* linear interpolation stays between the samples, and so does the
         * interpolated vd_dot column; without it the slopes are the values */
        for (size_t i = 0; i < sc->n; i++) {
            v = fmax(v, fabs(sc->vd_m_per_s[i]));
            if (sc->vd_dot_m_per_s2 != NULL) {
                d = fmax(d, fabs(sc->vd_dot_m_per_s2[i]));
            } else if (i + 1u < sc->n) {
                d = fmax(d, fabs((sc->vd_m_per_s[i + 1u] - sc->vd_m_per_s[i]) /
                                 (sc->t_s[i + 1u] - sc->t_s[i])));
            }
        }
        break;
    case SIL_SCENARIO_NONE:
    default:
        break;
    }
    *vd_max = v;
    *vd_dot_max = d;
}

double sil_scenario_time_since_edge(const sil_scenario_t *sc, double t_s)
{
    if (sc == NULL || !isfinite(t_s)) {
        return NO_EDGE_S;
    }
    switch (sc->kind) {
    case SIL_SCENARIO_SQUARE: {
        if (t_s < 0.0) {
            return NO_EDGE_S;
        }
        const double half = 0.5 * sc->period_s;
        return t_s - half * floor(t_s / half);
    }
    case SIL_SCENARIO_STEP:
        return t_s >= sc->t0_s ? t_s - sc->t0_s : NO_EDGE_S;
    case SIL_SCENARIO_SINE:
    case SIL_SCENARIO_FILE:
    case SIL_SCENARIO_FORCE:
    case SIL_SCENARIO_NONE:
    default:
        return NO_EDGE_S;
    }
}
