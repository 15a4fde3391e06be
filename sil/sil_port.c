/*
 * sil_port.c - HAL port for the host SIL (see sil_port.h).
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "epac/epac_defaults.h"
#include "epac/epac_hal.h"
#include "sil_port.h"

static sil_port_t *bound_port;

void sil_port_init(sil_port_t *ctx, sil_world_t *world)
{
    memset(ctx, 0, sizeof(*ctx));
    ctx->world = world;
    ctx->bus_ep = -1;
    epac_drive_config_t d;
    epac_drive_config_default(&d);
    ctx->board = d.board;
    sil_port_map_board((world != NULL) ? &world->cfg : NULL, &ctx->board);
}

void sil_port_bind(sil_port_t *ctx)
{
    bound_port = ctx;
}

/* The amplifier the world has: the board's defaults (epac_defaults.h). */
#define TRUE_AMP_N_PER_V EPAC_DEFAULT_AMP_N_PER_V
#define TRUE_AMP_OFFSET_V EPAC_DEFAULT_AMP_OFFSET_V
#define TRUE_ENABLE_ACTIVE_HIGH EPAC_DEFAULT_ENABLE_ACTIVE_HIGH

void sil_port_map_board(const sil_world_config_t *w, epac_board_config_t *b)
{
    if (w != NULL && w->sensor.resolution_m > 0.0) {
        b->enc_res_m = (float)w->sensor.resolution_m;
    }
}

/* The force the world's amplifier makes of the command through the board's
 * settings: the port outputs offset + F / scale volts, the amplifier turns
 * volts - its offset into its scale's newtons.  Settings equal to the
 * world's give F exactly. */
static double amp_force(const sil_port_t *ctx, double f_n)
{
    const epac_board_config_t *b = &ctx->board;
    if ((double)b->amp_n_per_v == (double)(float)TRUE_AMP_N_PER_V &&
        (double)b->amp_offset_v == (double)(float)TRUE_AMP_OFFSET_V) {
        return f_n;
    }
    const double volts = (double)b->amp_offset_v + f_n / (double)b->amp_n_per_v;
    return (volts - TRUE_AMP_OFFSET_V) * TRUE_AMP_N_PER_V;
}

/* The amplifier's enable as the world sees the line: the drive's state
 * through the board's polarity against the amplifier's own. */
static bool amp_enabled(const sil_port_t *ctx)
{
    const bool inverted = (double)ctx->board.enable_active_high != TRUE_ENABLE_ACTIVE_HIGH;
    return ctx->motor_enabled != inverted;
}

int sil_port_advance(sil_port_t *ctx, double dt_s)
{
    const double u = amp_enabled(ctx) ? amp_force(ctx, ctx->motor_enabled ? ctx->u_cmd_n : 0.0)
                                      : 0.0;
    if (sil_world_advance(ctx->world, u, dt_s) != 0) {
        return -1;
    }
    ctx->time_us += (uint64_t)llround(dt_s * 1.0e6);
    return 0;
}

epac_status_t epac_hal_init(void)
{
    return (bound_port != NULL && bound_port->world != NULL) ? EPAC_OK : EPAC_ERR_STATE;
}

epac_status_t sil_port_sample_encoder(sil_port_t *ctx, float *v_m_per_s)
{
    if (ctx == NULL || ctx->world == NULL || v_m_per_s == NULL) {
        return EPAC_ERR_SENSOR;
    }
    if (ctx->encoder_faults_to_inject > 0u) {
        ctx->encoder_faults_to_inject--;
        return EPAC_ERR_SENSOR;
    }
    double v = sil_world_measure(ctx->world);
    if (!isfinite(v)) {
        return EPAC_ERR_SENSOR;
    }
    /* the board's resolution against the encoder's own, and its direction */
    const double res = ctx->world->cfg.sensor.resolution_m;
    if (res > 0.0 && (double)ctx->board.enc_res_m != (double)(float)res) {
        v *= (double)ctx->board.enc_res_m / res;
    }
    if (ctx->board.enc_dir < 0.0f) {
        v = -v;
    }
    *v_m_per_s = (float)v;
    return EPAC_OK;
}

epac_status_t sil_port_sample_count(const sil_port_t *ctx, int32_t *count)
{
    if (ctx == NULL || ctx->world == NULL || count == NULL) {
        return EPAC_ERR_SENSOR;
    }
    const double res = (ctx->world->cfg.sensor.resolution_m > 0.0)
                           ? ctx->world->cfg.sensor.resolution_m : (double)ctx->board.enc_res_m;
    const double c = floor(sil_world_state(ctx->world)->x_m / res);
    if (!isfinite(c) || fabs(c) > 9.0e18) {
        return EPAC_ERR_SENSOR;
    }
    int64_t n = (int64_t)c;
    if (ctx->board.enc_dir < 0.0f) {
        n = -n;
    }
    *count = (int32_t)(uint32_t)((uint64_t)n & 0xFFFFFFFFu);   /* the counter wraps */
    return EPAC_OK;
}

epac_status_t epac_hal_encoder_count(int32_t *count)
{
    return sil_port_sample_count(bound_port, count);
}

epac_status_t epac_hal_board_configure(const epac_board_config_t *board, epac_param_id_t *bad_param)
{
    if (bad_param != NULL) {
        *bad_param = EPAC_PARAM_NONE;
    }
    if (bound_port == NULL || board == NULL) {
        return EPAC_ERR_RANGE;
    }
    bound_port->board = *board;   /* the drive validated the ranges; the world takes any */
    return EPAC_OK;
}

bool sil_port_velocity_is_mean(const sil_port_t *ctx)
{
    return ctx != NULL && ctx->world != NULL && ctx->world->cfg.sensor.resolution_m > 0.0;
}

epac_status_t sil_port_command(sil_port_t *ctx, float force_n, bool motor_enabled)
{
    if (ctx == NULL) {
        return EPAC_ERR_ACTUATOR;
    }
    if (motor_enabled != ctx->motor_enabled) {
        ctx->motor_enabled = motor_enabled;
        ctx->motor_enable_calls++;
    }
    if (!isfinite(force_n)) {
        return EPAC_ERR_ACTUATOR;
    }
    ctx->u_cmd_n = (double)force_n;   /* held; the world's actuator clips */
    ctx->force_commands++;
    return EPAC_OK;
}

epac_status_t epac_hal_encoder_velocity(float *v_m_per_s)
{
    return sil_port_sample_encoder(bound_port, v_m_per_s);
}

bool epac_hal_encoder_velocity_is_mean(void)
{
    return sil_port_velocity_is_mean(bound_port);
}

epac_status_t epac_hal_motor_force(float force_n)
{
    if (bound_port == NULL || !isfinite(force_n)) {
        return EPAC_ERR_ACTUATOR;
    }
    bound_port->u_cmd_n = (double)force_n;   /* held; the world's actuator clips */
    bound_port->force_commands++;
    return EPAC_OK;
}

epac_status_t epac_hal_motor_enable(bool enable)
{
    if (bound_port == NULL) {
        return enable ? EPAC_ERR_ACTUATOR : EPAC_OK;
    }
    bound_port->motor_enabled = enable;
    bound_port->motor_enable_calls++;
    return EPAC_OK;
}

void epac_hal_port_status(epac_port_status_t *st)
{
    memset(st, 0, sizeof(*st));
    st->clock = EPAC_CLOCK_CRYSTAL;   /* the host's clock */
    if (bound_port != NULL) {
        st->tick_overruns = (uint32_t)((bound_port->tick_overruns > UINT32_MAX)
                                           ? UINT32_MAX : bound_port->tick_overruns);
    }
}

epac_status_t sil_port_store_read(const sil_port_t *ctx, uint8_t *buf, size_t cap, size_t *len)
{
    *len = 0u;
    if (ctx == NULL || ctx->store_path == NULL) {
        return EPAC_ERR_UNSUPPORTED;
    }
    FILE *f = fopen(ctx->store_path, "rb");
    if (f == NULL) {
        return (errno == ENOENT) ? EPAC_ERR_EMPTY : EPAC_ERR_INPUT;
    }
    /* a file longer than cap: its first cap bytes (the drive judges them) */
    const size_t n = fread(buf, 1u, cap, f);
    const int bad = ferror(f);
    (void)fclose(f);
    if (bad) {
        return EPAC_ERR_INPUT;
    }
    *len = n;
    return (n == 0u) ? EPAC_ERR_EMPTY : EPAC_OK;
}

epac_status_t sil_port_store_write(sil_port_t *ctx, const uint8_t *rec, size_t len)
{
    if (ctx != NULL && ctx->store_path != NULL && ctx->motor_enabled) {
        return EPAC_ERR_STATE;   /* as a board refuses to write its flash */
    }
    return sil_port_store_put(ctx, rec, len);
}

epac_status_t sil_port_store_put(sil_port_t *ctx, const uint8_t *rec, size_t len)
{
    if (ctx == NULL || ctx->store_path == NULL) {
        return EPAC_ERR_UNSUPPORTED;
    }
    char tmp[4200];
    if (snprintf(tmp, sizeof(tmp), "%s.tmp", ctx->store_path) >= (int)sizeof(tmp)) {
        return EPAC_ERR_INPUT;
    }
    FILE *f = fopen(tmp, "wb");
    if (f == NULL) {
        return EPAC_ERR_INPUT;
    }
    const bool ok = fwrite(rec, 1u, len, f) == len;
    if (fclose(f) != 0 || !ok || rename(tmp, ctx->store_path) != 0) {
        (void)remove(tmp);
        return EPAC_ERR_INPUT;
    }
    ctx->store_writes++;
    return EPAC_OK;
}

epac_status_t epac_hal_param_store_read(uint8_t *buf, size_t cap, size_t *len)
{
    return sil_port_store_read(bound_port, buf, cap, len);
}

epac_status_t epac_hal_param_store_write(const uint8_t *rec, size_t len)
{
    return sil_port_store_write(bound_port, rec, len);
}

float epac_hal_motor_force_limit_n(void)
{
    if (bound_port != NULL && bound_port->world != NULL &&
        bound_port->world->cfg.actuator.force_max_n > 0.0) {
        return (float)bound_port->world->cfg.actuator.force_max_n;
    }
    return INFINITY;
}

uint32_t epac_hal_time_us(void)
{
    return (bound_port != NULL) ? (uint32_t)(bound_port->time_us & 0xFFFFFFFFu) : 0u;
}

/* The CAN half of the contract: the drive's endpoint on the SIL bus
 * (sil_bus.h).  Without a bus nothing can be sent (busy) and nothing
 * arrives (empty). */
epac_status_t epac_hal_can_send(const epac_can_frame_t *frame)
{
    if (bound_port == NULL || bound_port->bus == NULL || frame == NULL) {
        return EPAC_ERR_BUSY;
    }
    return (sil_bus_send(bound_port->bus, bound_port->bus_ep, frame) == 0) ? EPAC_OK
                                                                          : EPAC_ERR_BUSY;
}

epac_status_t epac_hal_can_receive(epac_can_frame_t *frame)
{
    if (bound_port == NULL || bound_port->bus == NULL || frame == NULL) {
        return EPAC_ERR_EMPTY;
    }
    return (sil_bus_recv(bound_port->bus, bound_port->bus_ep, frame) == 1) ? EPAC_OK
                                                                          : EPAC_ERR_EMPTY;
}

_Noreturn void epac_hal_assert_failed(const char *file, int line)
{
    fprintf(stderr, "epac: firmware assertion failed at %s:%d\n", file, line);
    abort();
}
