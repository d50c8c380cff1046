/* Checkpoint files of the run driver: the engine's saved state (its
 * tm_engine_ops save/restore pair) wrapped with what the driver needs to
 * resume bit for bit (engine name, a fingerprint of the scene, steps done,
 * the partial result document and its artifacts) and a checksum. Used by
 * tm_run_single; public so that tools can tell a checkpoint's step. */
#ifndef TUMBLER_CHECKPOINT_H
#define TUMBLER_CHECKPOINT_H

#include <cjson/cJSON.h>
#include <stddef.h>

#include "tumbler/engine.h"

/* Packs a checkpoint into malloc'd bytes (*out, *out_len; caller frees).
 * Returns TM_OK or TM_ENOMEM (or the engine's save failure). */
tm_status tm_checkpoint_pack(const tm_engine_ops *eng, const void *state, const cJSON *scene,
                             long steps, const tm_result *partial, unsigned char **out,
                             size_t *out_len);
/* Unpacks checkpoint bytes onto a state freshly init'ed from `scene`: calls
 * eng->restore, replaces res's document and artifacts with the saved ones
 * and sets *steps. Returns TM_OK, or TM_EINVAL when the bytes are damaged or
 * belong to another engine or scene (nothing is changed then, except that
 * the engine may have rejected its part). */
tm_status tm_checkpoint_unpack(const tm_engine_ops *eng, void *state, const cJSON *scene,
                               const void *data, size_t len, tm_result *res, long *steps);

#endif
