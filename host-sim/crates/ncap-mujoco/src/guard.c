/*
 * MuJoCo's fatal errors, caught in C.
 *
 * `mju_error` calls the user error handler and, if it returns, exits the
 * process. Our handler therefore never returns: it jumps (`longjmp`) back to
 * the guard set up by the wrapper below that made the call. Between the
 * guard and the handler lie only C frames (this file's wrapper and
 * MuJoCo's own simulation code), which hold no destructors to skip, so no
 * Rust frame is ever unwound or jumped over. Each wrapper returns 0 when
 * the call completed and 1 when it raised a fatal error, whose message is
 * then `ncap_fatal_message()`.
 *
 * The guard and the message are per thread: rollouts step their own data
 * in parallel, and a fatal error belongs to the thread that raised it.
 *
 * Model compilation (`mj_loadXML`) installs MuJoCo's own throwing handler
 * for its duration and reports errors in its error buffer; it is guarded
 * all the same, and the virtual file system it reads is freed on every
 * path.
 */
#include <setjmp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

/* The guard of the innermost wrapper running on this thread, if any. */
static _Thread_local jmp_buf *guard;
/* The last fatal error's message on this thread. */
static _Thread_local char message[1024];

static void on_error(const char *msg) {
    if (msg == NULL) {
        msg = "(no message)";
    }
    if (guard == NULL) {
        /* A MuJoCo call that no wrapper guards: there is nowhere to go
         * back to, and returning would let MuJoCo exit. */
        fprintf(stderr, "MuJoCo fatal error outside a guarded call: %s\n", msg);
        abort();
    }
    strncpy(message, msg, sizeof message - 1);
    message[sizeof message - 1] = '\0';
    longjmp(*guard, 1);
}

/* Install the error handler and `warning` as MuJoCo's process-wide
 * handlers. Called once, before any other MuJoCo call. */
void ncap_install_handlers(void (*warning)(const char *)) {
    mju_user_error = on_error;
    mju_user_warning = warning;
}

/* The message of the last fatal error raised on this thread. */
const char *ncap_fatal_message(void) { return message; }

/* Run `call` under a guard of its own (guards nest: the outer one is put
 * back on both paths). Expands to the body of a wrapper returning int. */
#define GUARDED(call)                                                       \
    do {                                                                    \
        jmp_buf here;                                                       \
        jmp_buf *outer = guard;                                             \
        guard = &here;                                                      \
        if (setjmp(here) != 0) {                                            \
            guard = outer;                                                  \
            return 1;                                                       \
        }                                                                   \
        call;                                                               \
        guard = outer;                                                      \
        return 0;                                                           \
    } while (0)

int ncap_step(const mjModel *m, mjData *d) { GUARDED(mj_step(m, d)); }
int ncap_step1(const mjModel *m, mjData *d) { GUARDED(mj_step1(m, d)); }
int ncap_step2(const mjModel *m, mjData *d) { GUARDED(mj_step2(m, d)); }
int ncap_forward(const mjModel *m, mjData *d) { GUARDED(mj_forward(m, d)); }
int ncap_reset_data(const mjModel *m, mjData *d) { GUARDED(mj_resetData(m, d)); }

int ncap_make_data(const mjModel *m, mjData **out) {
    GUARDED(*out = mj_makeData(m));
}

int ncap_name2id(const mjModel *m, int type, const char *name, int *out) {
    GUARDED(*out = mj_name2id(m, type, name));
}

/* Raise `msg` as a fatal error: the handler's path, for tests. */
int ncap_raise(const char *msg) { GUARDED(mju_error(msg)); }

/* Compile the MJCF text `xml` (`size` bytes) through a virtual file
 * system freed before returning. Returns 0 with `*out` the model, or NULL
 * with MuJoCo's reason in `error`; 1 on a fatal error; 2 if the file
 * system cannot be allocated; 3 if it is full; 4 for a duplicate name;
 * 5 if the file just made cannot be found in it. */
int ncap_load_xml(const char *xml, int size, char *error, int error_len, mjModel **out) {
    static const char name[] = "model.xml";
    *out = NULL;
    mjVFS *vfs = malloc(sizeof(mjVFS));
    if (vfs == NULL) {
        return 2;
    }
    mj_defaultVFS(vfs);
    int rc = mj_makeEmptyFileVFS(vfs, name, size);
    if (rc != 0) {
        mj_deleteVFS(vfs);
        free(vfs);
        return rc == 1 ? 3 : 4;
    }
    int i = mj_findFileVFS(vfs, name);
    if (i < 0) {
        mj_deleteVFS(vfs);
        free(vfs);
        return 5;
    }
    memcpy(vfs->filedata[i], xml, (size_t)size);

    jmp_buf here;
    jmp_buf *outer = guard;
    guard = &here;
    if (setjmp(here) != 0) {
        guard = outer;
        mj_deleteVFS(vfs);
        free(vfs);
        return 1;
    }
    *out = mj_loadXML(name, vfs, error, error_len);
    guard = outer;
    mj_deleteVFS(vfs);
    free(vfs);
    return 0;
}
