/*
 * test_socketcand_proto.c - the socketcand text protocol as pure functions
 * (sil/sil_socketcand_proto.h): every command form socketcand's protocol
 * defines, accepted exactly as wide as socketcand accepts it
 * (ids of exactly 3 or 8 hex digits), refused with the right reason
 * otherwise; frames formatted as socketcand sends them and parsed back; the
 * beacon; the framer over split, garbled and over-long streams.
 */
#include <stdio.h>
#include <string.h>

#include "unity.h"
#include "sil_canlog.h"
#include "sil_socketcand_proto.h"

#define BUF_LEN 600u

void test_parse_valid_commands(void);
void test_parse_id_width_is_3_or_8_digits(void);
void test_parse_refusals_named(void);
void test_parse_reads_only_len_bytes(void);
void test_format_frame_as_socketcand(void);
void test_format_send_round_trip(void);
void test_format_stat_and_beacon(void);
void test_framer_split_stream(void);
void test_framer_garbage_overlong_unterminated(void);

void setUp(void)
{
}

void tearDown(void)
{
}

static sil_scd_status_t parse(const char *text, sil_scd_cmd_t *cmd)
{
    return sil_scd_parse(text, strlen(text), cmd);
}

static epac_can_frame_t frame(uint32_t id, uint8_t flags, uint8_t dlc, const uint8_t *data)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = id;
    f.flags = flags;
    f.dlc = dlc;
    if (data != NULL) {
        memcpy(f.data, data, dlc);
    }
    return f;
}

void test_parse_valid_commands(void)
{
    sil_scd_cmd_t cmd;
    TEST_ASSERT_EQUAL_INT(SIL_SCD_OK, parse("< open can0 >", &cmd));
    TEST_ASSERT_EQUAL_INT(SIL_SCD_CMD_OPEN, cmd.kind);
    TEST_ASSERT_EQUAL_STRING("can0", cmd.channel);
    TEST_ASSERT_EQUAL_INT(SIL_SCD_OK, parse("< open vcan_1.a-b012345 >", &cmd)); /* 16 characters */
    TEST_ASSERT_EQUAL_STRING("vcan_1.a-b012345", cmd.channel);

    const struct {
        const char *text;
        sil_scd_kind_t kind;
    } bare[] = {
        {"< rawmode >", SIL_SCD_CMD_RAWMODE},
        {"< bcmmode >", SIL_SCD_CMD_BCMMODE},
        {"< controlmode >", SIL_SCD_CMD_CONTROLMODE},
        {"< echo >", SIL_SCD_CMD_ECHO},
        {"<echo>", SIL_SCD_CMD_ECHO},
        {"<\techo\r\n>", SIL_SCD_CMD_ECHO},
    };
    for (size_t i = 0; i < sizeof bare / sizeof bare[0]; i++) {
        TEST_ASSERT_EQUAL_INT_MESSAGE(SIL_SCD_OK, parse(bare[i].text, &cmd), bare[i].text);
        TEST_ASSERT_EQUAL_INT_MESSAGE(bare[i].kind, cmd.kind, bare[i].text);
    }

    /* python-can's form: lower-case, unpadded bytes, dlc in hex (= decimal for 0..8) */
    TEST_ASSERT_EQUAL_INT(SIL_SCD_OK, parse("< send 321 3 de ad 5 >", &cmd));
    TEST_ASSERT_EQUAL_INT(SIL_SCD_CMD_SEND, cmd.kind);
    const uint8_t d3[3] = {0xDE, 0xAD, 0x05};
    epac_can_frame_t want = frame(0x321, 0, 3, d3);
    TEST_ASSERT_EQUAL_MEMORY(&want, &cmd.frame, sizeof want);

    TEST_ASSERT_EQUAL_INT(SIL_SCD_OK, parse("< send 1AAAAAAA 2 1 F1 >", &cmd)); /* the protocol's example */
    const uint8_t d2[2] = {0x01, 0xF1};
    want = frame(0x1AAAAAAAu, EPAC_CAN_FLAG_EXT, 2, d2);
    TEST_ASSERT_EQUAL_MEMORY(&want, &cmd.frame, sizeof want);

    TEST_ASSERT_EQUAL_INT(SIL_SCD_OK, parse("< send 1ABCDEF0 0  >", &cmd));
    want = frame(0x1ABCDEF0u, EPAC_CAN_FLAG_EXT, 0, NULL);
    TEST_ASSERT_EQUAL_MEMORY(&want, &cmd.frame, sizeof want);

    TEST_ASSERT_EQUAL_INT(SIL_SCD_OK, parse("< send 7FF 8 0 1 2 3 4 5 6 ff >", &cmd));
    const uint8_t d8[8] = {0, 1, 2, 3, 4, 5, 6, 0xFF};
    want = frame(0x7FF, 0, 8, d8);
    TEST_ASSERT_EQUAL_MEMORY(&want, &cmd.frame, sizeof want);

    TEST_ASSERT_EQUAL_INT(SIL_SCD_OK, parse("< sendrtr 123 4 >", &cmd));
    TEST_ASSERT_EQUAL_INT(SIL_SCD_CMD_SENDRTR, cmd.kind);
    want = frame(0x123, EPAC_CAN_FLAG_RTR, 4, NULL);
    TEST_ASSERT_EQUAL_MEMORY(&want, &cmd.frame, sizeof want);
    TEST_ASSERT_EQUAL_INT(SIL_SCD_OK, parse("< sendrtr 1AAAAAAA 08 >", &cmd)); /* dlc "08" as socketcand's %hhu */
    want = frame(0x1AAAAAAAu, EPAC_CAN_FLAG_EXT | EPAC_CAN_FLAG_RTR, 8, NULL);
    TEST_ASSERT_EQUAL_MEMORY(&want, &cmd.frame, sizeof want);

    TEST_ASSERT_EQUAL_INT(SIL_SCD_OK, parse("< statistics 1000 >", &cmd));
    TEST_ASSERT_EQUAL_INT(SIL_SCD_CMD_STATISTICS, cmd.kind);
    TEST_ASSERT_EQUAL_UINT32(1000u, cmd.ival_ms);
    TEST_ASSERT_EQUAL_INT(SIL_SCD_OK, parse("< statistics 0 >", &cmd));
    TEST_ASSERT_EQUAL_UINT32(0u, cmd.ival_ms);
    TEST_ASSERT_EQUAL_INT(SIL_SCD_OK, parse("< statistics 1000000000 >", &cmd));
    TEST_ASSERT_EQUAL_UINT32(SIL_SCD_IVAL_MAX_MS, cmd.ival_ms);

    /* socketcand commands not implemented here: named, arguments unchecked */
    TEST_ASSERT_EQUAL_INT(SIL_SCD_OK, parse("< filter 0 0 123 1 FF >", &cmd));
    TEST_ASSERT_EQUAL_INT(SIL_SCD_CMD_UNSUPPORTED, cmd.kind);
    TEST_ASSERT_EQUAL_STRING("filter", cmd.verb);
    TEST_ASSERT_EQUAL_INT(SIL_SCD_OK, parse("< subscribe 0 0 123 >", &cmd));
    TEST_ASSERT_EQUAL_STRING("subscribe", cmd.verb);
    TEST_ASSERT_EQUAL_INT(SIL_SCD_OK,
                          parse("< muxfilter 0 0 123 2 FF 00 00 00 00 00 00 00 33 FF FF FF FF FF FF FF >", &cmd));
    TEST_ASSERT_EQUAL_STRING("muxfilter", cmd.verb);
    TEST_ASSERT_EQUAL_INT(SIL_SCD_OK, parse("< unsubscribe 123 >", &cmd));
    TEST_ASSERT_EQUAL_STRING("unsubscribe", cmd.verb);
}

/* A standard id is exactly 3 hex digits, an extended one exactly 8. */
void test_parse_id_width_is_3_or_8_digits(void)
{
    sil_scd_cmd_t cmd;
    const char *const refused[] = {
        "< send 20 1 01 >",     "< send 0020 1 01 >", "< send 1 0 >",       "< send 00123 0 >",
        "< send 000123 0 >",    "< send 0000123 0 >", "< send 000000123 0 >", "< sendrtr 20 0 >",
        "< sendrtr 0020 1 >",
    };
    for (size_t i = 0; i < sizeof refused / sizeof refused[0]; i++) {
        TEST_ASSERT_EQUAL_INT_MESSAGE(SIL_SCD_ERR_ID, parse(refused[i], &cmd), refused[i]);
        TEST_ASSERT_EQUAL_UINT32_MESSAGE(0u, cmd.frame.id, refused[i]); /* nothing half-filled */
    }
    TEST_ASSERT_EQUAL_INT(SIL_SCD_OK, parse("< send 020 1 01 >", &cmd));
    TEST_ASSERT_EQUAL_UINT32(0x020u, cmd.frame.id);
    TEST_ASSERT_EQUAL_INT(0, cmd.frame.flags);
    TEST_ASSERT_EQUAL_INT(SIL_SCD_OK, parse("< send 00000020 1 01 >", &cmd));
    TEST_ASSERT_EQUAL_UINT32(0x020u, cmd.frame.id);
    TEST_ASSERT_EQUAL_INT(EPAC_CAN_FLAG_EXT, cmd.frame.flags);
    /* the width decides, then the range: 800..FFF and 20000000.. are refused */
    TEST_ASSERT_EQUAL_INT(SIL_SCD_ERR_ID, parse("< send 800 0 >", &cmd));
    TEST_ASSERT_EQUAL_INT(SIL_SCD_ERR_ID, parse("< send FFF 0 >", &cmd));
    TEST_ASSERT_EQUAL_INT(SIL_SCD_ERR_ID, parse("< send 20000000 0 >", &cmd));
    TEST_ASSERT_EQUAL_INT(SIL_SCD_OK, parse("< send 1FFFFFFF 0 >", &cmd));
    TEST_ASSERT_EQUAL_UINT32(SIL_CAN_EFF_MAX, cmd.frame.id);
    TEST_ASSERT_EQUAL_INT(SIL_SCD_ERR_ID, parse("< send 12G 0 >", &cmd));
    TEST_ASSERT_EQUAL_INT(SIL_SCD_ERR_ID, parse("< send -12 0 >", &cmd));
}

void test_parse_refusals_named(void)
{
    const struct {
        const char *text;
        sil_scd_status_t st;
        sil_scd_kind_t kind;
    } cases[] = {
        {"<>", SIL_SCD_ERR_EMPTY, SIL_SCD_CMD_NONE},
        {"< \t >", SIL_SCD_ERR_EMPTY, SIL_SCD_CMD_NONE},
        {"< frobnicate >", SIL_SCD_ERR_UNKNOWN, SIL_SCD_CMD_NONE},
        {"< ECHO >", SIL_SCD_ERR_UNKNOWN, SIL_SCD_CMD_NONE}, /* verbs are case-sensitive */
        {"< frame 123 1.0 00 >", SIL_SCD_ERR_UNKNOWN, SIL_SCD_CMD_NONE}, /* a server message */
        {"< echo x >", SIL_SCD_ERR_ARGS, SIL_SCD_CMD_ECHO},
        {"< rawmode 1 >", SIL_SCD_ERR_ARGS, SIL_SCD_CMD_RAWMODE},
        {"< open >", SIL_SCD_ERR_ARGS, SIL_SCD_CMD_OPEN},
        {"< open can0 can1 >", SIL_SCD_ERR_ARGS, SIL_SCD_CMD_OPEN},
        {"< open can/0 >", SIL_SCD_ERR_CHANNEL, SIL_SCD_CMD_OPEN},
        {"< open abcdefghijklmnopq >", SIL_SCD_ERR_CHANNEL, SIL_SCD_CMD_OPEN}, /* 17 characters */
        {"< send 123 >", SIL_SCD_ERR_ARGS, SIL_SCD_CMD_SEND},
        {"< send 123 9 >", SIL_SCD_ERR_DLC, SIL_SCD_CMD_SEND},
        {"< send 123 A >", SIL_SCD_ERR_DLC, SIL_SCD_CMD_SEND},
        {"< send 123 008 >", SIL_SCD_ERR_DLC, SIL_SCD_CMD_SEND},
        {"< send 123 2 01 >", SIL_SCD_ERR_ARGS, SIL_SCD_CMD_SEND},
        {"< send 123 1 01 02 >", SIL_SCD_ERR_ARGS, SIL_SCD_CMD_SEND},
        {"< send 123 1 100 >", SIL_SCD_ERR_DATA, SIL_SCD_CMD_SEND},
        {"< send 123 1 0x >", SIL_SCD_ERR_DATA, SIL_SCD_CMD_SEND},
        {"< sendrtr 123 2 00 00 >", SIL_SCD_ERR_ARGS, SIL_SCD_CMD_SENDRTR},
        {"< statistics >", SIL_SCD_ERR_ARGS, SIL_SCD_CMD_STATISTICS},
        {"< statistics 1000000001 >", SIL_SCD_ERR_IVAL, SIL_SCD_CMD_STATISTICS},
        {"< statistics 99999999999 >", SIL_SCD_ERR_IVAL, SIL_SCD_CMD_STATISTICS},
        {"< statistics -1 >", SIL_SCD_ERR_IVAL, SIL_SCD_CMD_STATISTICS},
        {"< echo > x", SIL_SCD_ERR_FORM, SIL_SCD_CMD_NONE},   /* does not end with > */
        {"x< echo >", SIL_SCD_ERR_FORM, SIL_SCD_CMD_NONE},    /* does not start with < */
        {"< ec<ho >", SIL_SCD_ERR_FORM, SIL_SCD_CMD_NONE},    /* < inside */
        {"< echo \x01>", SIL_SCD_ERR_FORM, SIL_SCD_CMD_NONE}, /* control byte */
        {"< echo \xC3\xA9 >", SIL_SCD_ERR_FORM, SIL_SCD_CMD_NONE}, /* not ASCII */
        {"<", SIL_SCD_ERR_FORM, SIL_SCD_CMD_NONE},
        {"< send 123 8 1 2 3 4 5 6 7 8 9 10 11 12 13 14 >", SIL_SCD_ERR_ARGS, SIL_SCD_CMD_SEND}, /* > 16 tokens */
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        sil_scd_cmd_t cmd;
        TEST_ASSERT_EQUAL_INT_MESSAGE(cases[i].st, parse(cases[i].text, &cmd), cases[i].text);
        TEST_ASSERT_EQUAL_INT_MESSAGE(cases[i].kind, cmd.kind, cases[i].text);
        TEST_ASSERT_TRUE_MESSAGE(strcmp(sil_scd_status_str(cases[i].st), "unknown status") != 0, cases[i].text);
    }
    /* syntax errors of known commands (socketcand does not answer them) vs the rest */
    TEST_ASSERT_TRUE(sil_scd_status_is_syntax(SIL_SCD_ERR_ID));
    TEST_ASSERT_TRUE(sil_scd_status_is_syntax(SIL_SCD_ERR_ARGS));
    TEST_ASSERT_FALSE(sil_scd_status_is_syntax(SIL_SCD_ERR_UNKNOWN));
    TEST_ASSERT_FALSE(sil_scd_status_is_syntax(SIL_SCD_ERR_EMPTY));
    TEST_ASSERT_FALSE(sil_scd_status_is_syntax(SIL_SCD_OK));
    /* too long, NULL arguments */
    char longcmd[SIL_SCD_CMD_MAX + 2u];
    memset(longcmd, ' ', sizeof longcmd);
    longcmd[0] = '<';
    memcpy(longcmd + 1, "echo", 4);
    longcmd[SIL_SCD_CMD_MAX - 1u] = '>';
    sil_scd_cmd_t cmd;
    TEST_ASSERT_EQUAL_INT(SIL_SCD_OK, sil_scd_parse(longcmd, SIL_SCD_CMD_MAX, &cmd)); /* exactly the limit */
    longcmd[SIL_SCD_CMD_MAX - 1u] = ' ';
    longcmd[SIL_SCD_CMD_MAX] = '>';
    TEST_ASSERT_EQUAL_INT(SIL_SCD_ERR_FORM, sil_scd_parse(longcmd, SIL_SCD_CMD_MAX + 1u, &cmd));
    TEST_ASSERT_EQUAL_INT(SIL_SCD_ERR_FORM, sil_scd_parse(NULL, 4, &cmd));
    TEST_ASSERT_EQUAL_INT(SIL_SCD_ERR_FORM, sil_scd_parse("<>", 2, NULL));
}

/* The text need not be NUL-terminated: only len bytes are read. */
void test_parse_reads_only_len_bytes(void)
{
    const char text[] = "< send 123 1 AA >< send 456 0 >";
    sil_scd_cmd_t cmd;
    TEST_ASSERT_EQUAL_INT(SIL_SCD_OK, sil_scd_parse(text, 17, &cmd));
    TEST_ASSERT_EQUAL_UINT32(0x123u, cmd.frame.id);
    TEST_ASSERT_EQUAL_INT(1, cmd.frame.dlc);
    TEST_ASSERT_EQUAL_UINT8(0xAA, cmd.frame.data[0]);
    TEST_ASSERT_EQUAL_INT(SIL_SCD_OK, sil_scd_parse(text + 17, 14, &cmd));
    TEST_ASSERT_EQUAL_UINT32(0x456u, cmd.frame.id);
}

void test_format_frame_as_socketcand(void)
{
    char buf[BUF_LEN];
    const uint8_t d[8] = {0, 1, 2, 3, 4, 5, 6, 0xFF};
    epac_can_frame_t f = frame(0x123, 0, 4, d);
    TEST_ASSERT_EQUAL_UINT32(32u, (uint32_t)sil_scd_format_frame(buf, sizeof buf, 12500000u, &f));
    TEST_ASSERT_EQUAL_STRING("< frame 123 12.500000 00010203 >", buf);
    f = frame(0x1ABCDEF0u, EPAC_CAN_FLAG_EXT, 8, d);
    (void)sil_scd_format_frame(buf, sizeof buf, 1700000000123456u, &f);
    TEST_ASSERT_EQUAL_STRING("< frame 1ABCDEF0 1700000000.123456 00010203040506FF >", buf);
    f = frame(0x005, EPAC_CAN_FLAG_EXT, 0, NULL);
    (void)sil_scd_format_frame(buf, sizeof buf, 0u, &f);
    TEST_ASSERT_EQUAL_STRING("< frame 00000005 0.000000  >", buf);
    f = frame(0x123, EPAC_CAN_FLAG_RTR, 2, NULL);
    (void)sil_scd_format_frame(buf, sizeof buf, 1000001u, &f);
    TEST_ASSERT_EQUAL_STRING("< rtr 123 1.000001 2 >", buf);
    /* error frames: the class in %03X as socketcand prints it, no data */
    f = frame(0x004, EPAC_CAN_FLAG_ERR, 8, d);
    (void)sil_scd_format_frame(buf, sizeof buf, 12500000u, &f);
    TEST_ASSERT_EQUAL_STRING("< error 004 12.500000 >", buf);
    f = frame(0x1234u, EPAC_CAN_FLAG_ERR, 8, d);
    (void)sil_scd_format_frame(buf, sizeof buf, 12500000u, &f);
    TEST_ASSERT_EQUAL_STRING("< error 1234 12.500000 >", buf);
    /* invalid frames and short buffers give 0 and an empty string */
    f = frame(0x800, 0, 0, NULL);
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)sil_scd_format_frame(buf, sizeof buf, 0u, &f));
    TEST_ASSERT_EQUAL_STRING("", buf);
    f = frame(0x123, 0, 4, d);
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)sil_scd_format_frame(buf, 32u, 12500000u, &f));
    TEST_ASSERT_EQUAL_STRING("", buf);
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)sil_scd_format_frame(buf, sizeof buf, 0u, NULL));
}

/* Every kind of frame a client can send formats to a command that parses
 * back to the same frame. */
void test_format_send_round_trip(void)
{
    const uint8_t d[8] = {0xDE, 0xAD, 0xBE, 0xEF, 0x00, 0x01, 0x7F, 0x80};
    const epac_can_frame_t frames[] = {
        frame(0x000, 0, 0, NULL),
        frame(0x7FF, 0, 8, d),
        frame(0x021, 0, 3, d),
        frame(0x00000000u, EPAC_CAN_FLAG_EXT, 1, d),
        frame(SIL_CAN_EFF_MAX, EPAC_CAN_FLAG_EXT, 8, d),
        frame(0x123, EPAC_CAN_FLAG_RTR, 0, NULL),
        frame(0x1AAAAAAAu, EPAC_CAN_FLAG_EXT | EPAC_CAN_FLAG_RTR, 8, NULL),
    };
    for (size_t i = 0; i < sizeof frames / sizeof frames[0]; i++) {
        char buf[BUF_LEN];
        const size_t n = sil_scd_format_send(buf, sizeof buf, &frames[i]);
        TEST_ASSERT_GREATER_THAN_INT(0, (int)n);
        sil_scd_cmd_t cmd;
        TEST_ASSERT_EQUAL_INT_MESSAGE(SIL_SCD_OK, sil_scd_parse(buf, n, &cmd), buf);
        TEST_ASSERT_EQUAL_MEMORY_MESSAGE(&frames[i], &cmd.frame, sizeof cmd.frame, buf);
    }
    char buf[BUF_LEN];
    epac_can_frame_t f = frame(0x021, 0, 2, d);
    (void)sil_scd_format_send(buf, sizeof buf, &f);
    TEST_ASSERT_EQUAL_STRING("< send 021 2 DE AD >", buf);
    f = frame(0x004, EPAC_CAN_FLAG_ERR, 8, d); /* a client cannot send an error frame */
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)sil_scd_format_send(buf, sizeof buf, &f));
}

void test_format_stat_and_beacon(void)
{
    char buf[BUF_LEN];
    (void)sil_scd_format_stat(buf, sizeof buf, 10u, 2u, 0x100000003ull, 4u);
    TEST_ASSERT_EQUAL_STRING("< stat 10 2 3 4 >", buf); /* modulo 2^32, as socketcand's %u */

    const size_t n = sil_scd_format_beacon(buf, sizeof buf, "host<&\"x", "epac SIL", "127.0.0.1", 29536u, "can0");
    TEST_ASSERT_GREATER_THAN_INT(0, (int)n);
    TEST_ASSERT_EQUAL_STRING("<CANBeacon name=\"host___x\" type=\"SocketCAN\" description=\"epac SIL\">\n"
                             "<URL>can://127.0.0.1:29536</URL><Bus name=\"can0\"/></CANBeacon>",
                             buf);
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)sil_scd_format_beacon(buf, sizeof buf, "h", "d", "127.0.0.1", 0u, "can0"));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)sil_scd_format_beacon(buf, sizeof buf, "h", "d", "local\"host", 1u, "can0"));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)sil_scd_format_beacon(buf, sizeof buf, "h", "d", "127.0.0.1", 1u, "c\"an"));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)sil_scd_format_beacon(buf, 40u, "h", "d", "127.0.0.1", 1u, "can0"));
    TEST_ASSERT_TRUE(sil_scd_channel_is_valid("can0"));
    TEST_ASSERT_FALSE(sil_scd_channel_is_valid(""));
    TEST_ASSERT_FALSE(sil_scd_channel_is_valid("abcdefghijklmnopq"));
    TEST_ASSERT_FALSE(sil_scd_channel_is_valid(NULL));
}

/* Feed all of s (in pieces of `step` bytes) and collect the events' texts
 * as "E:text|" into out. */
static void feed_all(sil_scd_framer_t *fr, const char *s, size_t len, size_t step, char *out, size_t cap)
{
    static const char tags[] = {'-', 'C', 'G', 'O', 'U'};
    out[0] = '\0';
    for (size_t off = 0; off < len;) {
        const size_t piece = len - off < step ? len - off : step;
        size_t used = 0;
        const sil_scd_event_t ev = sil_scd_framer_feed(fr, s + off, piece, &used);
        TEST_ASSERT_TRUE(used <= piece);
        TEST_ASSERT_TRUE(used > 0u || ev != SIL_SCD_EV_NONE);
        off += used;
        if (ev != SIL_SCD_EV_NONE) {
            const size_t at = strlen(out);
            (void)snprintf(out + at, cap - at, "%c:%s|", tags[ev], fr->text);
        }
    }
}

void test_framer_split_stream(void)
{
    const char stream[] = "< hi >\n<send 123 1 AA>  < echo >";
    char got[BUF_LEN];
    for (size_t step = 1; step <= sizeof stream; step++) { /* every way to split it */
        sil_scd_framer_t fr;
        sil_scd_framer_init(&fr);
        feed_all(&fr, stream, sizeof stream - 1u, step, got, sizeof got);
        TEST_ASSERT_EQUAL_STRING("C:< hi >|C:<send 123 1 AA>|C:< echo >|", got);
    }
}

void test_framer_garbage_overlong_unterminated(void)
{
    char stream[BUF_LEN];
    size_t n = 0;
    const char head[] = "hello world\n< send 12< echo >";
    memcpy(stream, head, sizeof head - 1u);
    n += sizeof head - 1u;
    stream[n++] = '<'; /* an over-long command: SIL_SCD_CMD_MAX bytes without '>' */
    for (size_t i = 1; i < SIL_SCD_CMD_MAX + 10u; i++) {
        stream[n++] = 'x';
    }
    stream[n++] = '>';
    const char tail[] = "< ok ";
    memcpy(stream + n, tail, sizeof tail - 1u);
    n += sizeof tail - 1u;
    stream[n++] = '\0'; /* a NUL ends a command */
    stream[n++] = '\0'; /* and outside one is garbage */
    memcpy(stream + n, "<echo>", 6);
    n += 6u;

    char want[BUF_LEN];
    char xs[SIL_SCD_CMD_MAX];
    xs[0] = '<';
    memset(xs + 1, 'x', SIL_SCD_CMD_MAX - 2u);
    xs[SIL_SCD_CMD_MAX - 1u] = '\0';
    (void)snprintf(want, sizeof want, "G:h|G:w|U:< send 12|C:< echo >|O:%s|U:< ok |G:?|C:<echo>|", xs);
    char got[BUF_LEN];
    const size_t steps[] = {1u, 7u, n};
    for (size_t k = 0; k < sizeof steps / sizeof steps[0]; k++) {
        sil_scd_framer_t fr;
        sil_scd_framer_init(&fr);
        feed_all(&fr, stream, n, steps[k], got, sizeof got);
        TEST_ASSERT_EQUAL_STRING(want, got);
        sil_scd_cmd_t cmd;
        TEST_ASSERT_EQUAL_INT(SIL_SCD_OK, sil_scd_parse(fr.text, fr.len, &cmd)); /* the last one */
        TEST_ASSERT_EQUAL_INT(SIL_SCD_CMD_ECHO, cmd.kind);
    }
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_parse_valid_commands);
    RUN_TEST(test_parse_id_width_is_3_or_8_digits);
    RUN_TEST(test_parse_refusals_named);
    RUN_TEST(test_parse_reads_only_len_bytes);
    RUN_TEST(test_format_frame_as_socketcand);
    RUN_TEST(test_format_send_round_trip);
    RUN_TEST(test_format_stat_and_beacon);
    RUN_TEST(test_framer_split_stream);
    RUN_TEST(test_framer_garbage_overlong_unterminated);
    return UNITY_END();
}
