/* kinescore_native: the few Zenoh calls a kinescore game client needs, as a C ABI (src/lib.rs).
 *
 * Every call returns 0 (ksn_get, ksn_drain: a count) on success and -1 on failure, with the reason in
 * ksn_last_error (per thread). Subscribers file what they receive, in arrival order, in the session's
 * one queue; ksn_drain hands it out on the calling thread. No callback ever runs on a Zenoh thread.
 * Key and payload pointers handed to a callback are valid only during that call. */
#ifndef KINESCORE_NATIVE_H
#define KINESCORE_NATIVE_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define KSN_ABI_VERSION 1

typedef struct KsnSession KsnSession;
typedef struct KsnSubscriber KsnSubscriber;

#define KSN_QUEUE_CAPACITY 65536

/* tag: the one the value's subscriber was declared with. */
typedef void (*ksn_value_callback)(void *context, uint64_t tag, const uint8_t *key, size_t key_len,
                                   const uint8_t *payload, size_t payload_len);
/* ok: 1 for a reply, 0 for an error reply (empty key, the error's payload). */
typedef void (*ksn_reply_callback)(void *context, int32_t ok, const uint8_t *key, size_t key_len,
                                   const uint8_t *payload, size_t payload_len);

uint32_t ksn_abi_version(void);
/* Copies the last error, NUL-terminated and cut to capacity; returns its full length (0: none). */
size_t ksn_last_error(uint8_t *buffer, size_t capacity);

/* config_json5: a Zenoh configuration, e.g. {mode: "client", connect: {endpoints: ["tcp/127.0.0.1:7447"]}} */
int32_t ksn_open(const char *config_json5, KsnSession **out);
/* No other call on this session may be running (stop the thread in ksn_drain first). */
int32_t ksn_close(KsnSession *session);

/* Values put on key_expr (wildcards allowed) go to the session's queue with this tag. */
int32_t ksn_subscribe(const KsnSession *session, const char *key_expr, uint64_t tag, KsnSubscriber **out);
/* Values it filed before may still be in the queue: skip tags you no longer know. */
int32_t ksn_unsubscribe(KsnSubscriber *subscriber);

/* Waits up to timeout_ms (0: not at all) for the first value, then takes those already queued, up to
 * max_values, calling callback for each on this thread. One thread at a time; not from its callback. */
int32_t ksn_drain(const KsnSession *session, uint64_t timeout_ms, uint32_t max_values,
                  ksn_value_callback callback, void *context);
/* Values dropped because the queue was full (KSN_QUEUE_CAPACITY). */
uint64_t ksn_dropped(const KsnSession *session);

/* Payload sent with encoding application/json. */
int32_t ksn_put(const KsnSession *session, const char *key, const uint8_t *payload, size_t payload_len);

/* Blocks up to timeout_ms; callback runs on the calling thread for each reply. payload may be NULL. */
int32_t ksn_get(const KsnSession *session, const char *selector, const uint8_t *payload,
                size_t payload_len, uint64_t timeout_ms, ksn_reply_callback callback, void *context);

#ifdef __cplusplus
}
#endif

#endif
