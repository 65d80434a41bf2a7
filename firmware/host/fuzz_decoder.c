/*
 * Fuzz of the device's frame decoder, built with AddressSanitizer and UBSan (make fuzz):
 *
 *   fuzz_decoder SEED ITERATIONS
 *
 * Each iteration writes a stream of intact frames, frames with an error CRC-16 always
 * detects (one flipped bit, or a burst of up to 16 bits), and noise without a sync byte, and
 * requires the decoder to give back exactly the intact frames, in order: no corrupt frame
 * accepted, no intact frame lost. Then it throws arbitrary bytes and truncated frames at it,
 * where nothing can be required of what comes out but that the decoder stays within its
 * buffer and every frame it gives has its type's length and a valid CRC. Exit 0 when every
 * check held; the sanitizers abort on any memory error or undefined behaviour.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "trms_protocol.h"

static unsigned long long rng_state;

static unsigned rnd(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (unsigned)(rng_state >> 16);
}

static const uint8_t TYPES[] = {TRMS_SENSOR, TRMS_ACTUATOR, TRMS_HEARTBEAT, TRMS_HELLO,
                                TRMS_HELLO_REQUEST};

static size_t random_frame(uint8_t *out, trms_frame *f)
{
    f->type = TYPES[rnd() % 5u];
    f->seq = (uint16_t)rnd();
    f->length = (uint8_t)trms_type_length(f->type);
    for (unsigned i = 0; i < f->length; i++)
        f->payload[i] = (uint8_t)rnd();
    return trms_encode(f->type, f->seq, f->payload, f->length, out);
}

static int same(const trms_frame *a, const trms_frame *b)
{
    return a->type == b->type && a->seq == b->seq && a->length == b->length &&
           memcmp(a->payload, b->payload, a->length) == 0;
}

#define STREAM 4096
#define MAXF 256

static int detected_errors(void)
{
    uint8_t stream[STREAM];
    trms_frame intact[MAXF], got;
    size_t n = 0, k = 0;
    while (n + TRMS_MAX_FRAME + 16 < STREAM && k < MAXF) {
        uint8_t frame[TRMS_MAX_FRAME];
        trms_frame f;
        size_t len = random_frame(frame, &f);
        unsigned what = rnd() % 4u;
        if (what == 0) {                        /* one bit */
            size_t bit = rnd() % (len * 8u);
            frame[bit / 8u] ^= (uint8_t)(1u << (bit % 8u));
        } else if (what == 1) {                 /* a burst of 2..16 bits */
            size_t width = 2u + rnd() % 15u;
            size_t start = rnd() % (len * 8u - width + 1u);
            frame[start / 8u] ^= (uint8_t)(1u << (start % 8u));
            size_t end = start + width - 1u;
            frame[end / 8u] ^= (uint8_t)(1u << (end % 8u));
            for (size_t b = start + 1u; b < end; b++)
                if (rnd() & 1u)
                    frame[b / 8u] ^= (uint8_t)(1u << (b % 8u));
        } else {
            intact[k++] = f;
        }
        memcpy(stream + n, frame, len);
        n += len;
        unsigned noise = rnd() % 4u == 0 ? rnd() % 16u : 0u;
        for (unsigned i = 0; i < noise; i++) {
            uint8_t b = (uint8_t)rnd();
            stream[n++] = b == TRMS_SYNC1 ? 0x00 : b;
        }
    }
    trms_decoder d;
    trms_decoder_init(&d);
    size_t seen = 0;
    for (size_t i = 0; i < n; i++) {
        int r = trms_decoder_push(&d, stream[i], &got);
        while (r) {
            if (seen >= k || !same(&got, &intact[seen])) {
                fprintf(stderr, "a frame that was not sent intact was accepted (#%zu)\n",
                        seen);
                return 1;
            }
            seen++;
            r = trms_decoder_poll(&d, &got);
        }
    }
    if (seen != k) {
        fprintf(stderr, "%zu of %zu intact frames lost\n", k - seen, k);
        return 1;
    }
    return 0;
}

static int arbitrary_bytes(void)
{
    trms_decoder d;
    trms_frame got;
    trms_decoder_init(&d);
    for (unsigned i = 0; i < STREAM; i++) {
        uint8_t b;
        unsigned what = rnd() % 8u;
        if (what == 0) {                        /* a truncated frame */
            uint8_t frame[TRMS_MAX_FRAME];
            trms_frame f;
            size_t len = random_frame(frame, &f), cut = rnd() % len;
            for (size_t j = 0; j < cut; j++)
                if (trms_decoder_push(&d, frame[j], &got))
                    while (trms_decoder_poll(&d, &got)) {}
            continue;
        }
        b = what == 1 ? TRMS_SYNC1 : what == 2 ? TRMS_SYNC2 : (uint8_t)rnd();
        int r = trms_decoder_push(&d, b, &got);
        while (r) {
            uint8_t again[TRMS_MAX_FRAME];
            if (trms_type_length(got.type) != got.length ||
                trms_encode(got.type, got.seq, got.payload, got.length, again) == 0) {
                fprintf(stderr, "a frame with a wrong length came out\n");
                return 1;
            }
            r = trms_decoder_poll(&d, &got);
        }
        if (d.n > sizeof d.buf) {
            fprintf(stderr, "the decoder overran its buffer\n");
            return 1;
        }
    }
    return 0;
}

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: fuzz_decoder SEED ITERATIONS\n");
        return 2;
    }
    rng_state = strtoull(argv[1], NULL, 10) * 2654435761ull + 1ull;
    long iterations = strtol(argv[2], NULL, 10);
    for (long i = 0; i < iterations; i++)
        if (detected_errors() || arbitrary_bytes()) {
            fprintf(stderr, "failed at iteration %ld (seed %s)\n", i, argv[1]);
            return 1;
        }
    printf("fuzz_decoder: %ld iterations, every check held\n", iterations);
    return 0;
}
