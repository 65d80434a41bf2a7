/*
 * The bridge's serial protocol, version 1 (docs/bridge-protocol.md), for the device side:
 * CRC-16/CCITT-FALSE, frame encoding, and a decoder that resynchronises exactly as the host's
 * (trms_bridge.protocol.FrameDecoder) and keeps the same counters.
 *
 * C99, no dynamic memory, no I/O: the caller hands bytes in and takes frames out.
 * All multi-byte fields are little-endian on the wire, whatever the CPU.
 */
#ifndef TRMS_PROTOCOL_H
#define TRMS_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

#define TRMS_SYNC1 0xA5u
#define TRMS_SYNC2 0x5Au
#define TRMS_VERSION 1u
#define TRMS_HEADER_SIZE 7u
#define TRMS_CRC_SIZE 2u
#define TRMS_MAX_PAYLOAD 20u
#define TRMS_MAX_FRAME (TRMS_HEADER_SIZE + TRMS_MAX_PAYLOAD + TRMS_CRC_SIZE)

/* frame types and their payload lengths */
enum trms_type {
    TRMS_SENSOR = 0x10,
    TRMS_ACTUATOR = 0x20,
    TRMS_HEARTBEAT = 0x30,
    TRMS_HELLO = 0x40,
    TRMS_HELLO_REQUEST = 0x41
};
#define TRMS_SENSOR_LEN 20u
#define TRMS_ACTUATOR_LEN 5u
#define TRMS_HEARTBEAT_LEN 4u
#define TRMS_HELLO_LEN 12u
#define TRMS_HELLO_REQUEST_LEN 0u

/* SENSOR status flags */
#define TRMS_ST_WATCHDOG (1u << 0)
#define TRMS_ST_ESTOP (1u << 1)
#define TRMS_ST_LIMIT (1u << 2)
#define TRMS_ST_DRIVER_FAULT (1u << 3)
#define TRMS_ST_ENCODER_FAULT (1u << 4)
#define TRMS_ST_BOOT (1u << 5)
#define TRMS_ST_RX_ERROR (1u << 6)

/* ACTUATOR flags */
#define TRMS_ACT_ENABLE (1u << 0)
#define TRMS_ACT_CLEAR (1u << 1)

typedef struct {
    uint32_t device_time_us;
    int32_t pitch_counts;
    int32_t yaw_counts;
    int16_t applied_main_mv;
    int16_t applied_tail_mv;
    uint16_t status;
    uint16_t last_actuator_seq;
} trms_sensor;

typedef struct {
    int16_t main_mv;
    int16_t tail_mv;
    uint8_t flags;
} trms_actuator;

typedef struct {
    uint8_t protocol;
    uint8_t firmware_major;
    uint8_t firmware_minor;
    uint8_t reserved;
    uint16_t rate_hz;
    uint16_t watchdog_ms;
    uint16_t pitch_counts_per_turn;
    uint16_t yaw_counts_per_turn;
} trms_hello;

/* A valid frame: its type, sequence number and payload bytes. */
typedef struct {
    uint8_t type;
    uint16_t seq;
    uint8_t length;
    uint8_t payload[TRMS_MAX_PAYLOAD];
} trms_frame;

/* CRC-16/CCITT-FALSE of data[0..n), continuing from crc (0xFFFF to start). */
uint16_t trms_crc16(const uint8_t *data, size_t n, uint16_t crc);

/* The payload length of a frame type, or -1 for a type the protocol does not have. */
int trms_type_length(uint8_t type);

/* Write one frame into out (room for TRMS_MAX_FRAME bytes); returns its size, or 0 if the
 * type is unknown or length is not that type's. */
size_t trms_encode(uint8_t type, uint16_t seq, const uint8_t *payload, uint8_t length,
                   uint8_t *out);

/* Payloads of the typed frames, and back. */
void trms_pack_sensor(const trms_sensor *s, uint8_t out[TRMS_SENSOR_LEN]);
void trms_pack_hello(const trms_hello *h, uint8_t out[TRMS_HELLO_LEN]);
void trms_pack_heartbeat(uint32_t time_ms, uint8_t out[TRMS_HEARTBEAT_LEN]);
void trms_unpack_actuator(const uint8_t in[TRMS_ACTUATOR_LEN], trms_actuator *a);

/* The receiver. Feed it bytes one at a time; it holds at most one frame. */
typedef struct {
    uint8_t buf[TRMS_MAX_FRAME];
    size_t n;                   /* bytes held, buf[0] == TRMS_SYNC1 when n > 0 */
    int have_seq;
    uint16_t last_seq;
    uint32_t frames, crc_errors, bad_headers, skipped_bytes, seq_gaps;
} trms_decoder;

void trms_decoder_init(trms_decoder *d);

/* Take one byte and return the first frame it completes (1, copied into *frame) or 0.
 * Corrupt, truncated and unknown frames are counted and dropped; the decoder resynchronises
 * on the next sync, exactly as docs/bridge-protocol.md says. A byte that ends a corrupt frame
 * can release more than one frame that hid inside it: after a 1, call trms_decoder_poll until
 * it returns 0. */
int trms_decoder_push(trms_decoder *d, uint8_t byte, trms_frame *frame);
int trms_decoder_poll(trms_decoder *d, trms_frame *frame);

#endif
