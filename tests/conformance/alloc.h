/* The conformance suite's allocator (alloc.c): counts live blocks allocated by
 * libtumbler and cJSON, and can make the n-th allocation after arming fail. */
#ifndef CONF_ALLOC_H
#define CONF_ALLOC_H

#include <cjson/cJSON.h>

/* Allocations are of two kinds: libtumbler's own (malloc, calloc, realloc
 * called from its objects) and cJSON's (through its hooks). */
enum { CONF_DIRECT, CONF_CJSON };
/* Resets the call counts; the fail_at-th allocation of `kind` from now
 * returns NULL (0: none fails). */
void conf_alloc_arm(int kind, long fail_at);
/* Allocations of `kind` since the last arm. */
long conf_alloc_calls(int kind);
/* Whether the armed failure has happened. */
int conf_alloc_fired(void);
/* Blocks allocated through the wrappers and not yet freed. */
long conf_alloc_live(void);
/* Routes cJSON's allocations through the wrappers (call before any cJSON). */
void conf_alloc_hook_cjson(void);

#endif
