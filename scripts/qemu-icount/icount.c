/*
 * A QEMU TCG plugin that counts executed guest instructions inside windows
 * opened by executing the instruction at address `start` and closed by the
 * instruction at `end` (the firmware's ncap_probe_start / ncap_probe_end).
 * At exit it prints one line per window: "window <k> <instructions>".
 *
 *   qemu-system-arm ... -plugin ./libicount.so,start=0x1234,end=0x1240
 *
 * Debian's qemu-system-arm 7.2 loads plugins but ships no qemu-plugin.h, so
 * the few API entry points used are declared here (plugin API version 1).
 */
#include <inttypes.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef uint64_t plugin_id;
struct qemu_plugin_tb;
struct qemu_plugin_insn;
enum cb_flags { CB_NO_REGS = 0 };
enum inline_op { INLINE_ADD_U64 = 0 };

extern void qemu_plugin_register_vcpu_tb_trans_cb(
    plugin_id id, void (*cb)(plugin_id, struct qemu_plugin_tb *));
extern size_t qemu_plugin_tb_n_insns(const struct qemu_plugin_tb *tb);
extern struct qemu_plugin_insn *qemu_plugin_tb_get_insn(const struct qemu_plugin_tb *tb, size_t i);
extern uint64_t qemu_plugin_insn_vaddr(const struct qemu_plugin_insn *insn);
extern void qemu_plugin_register_vcpu_insn_exec_cb(
    struct qemu_plugin_insn *insn, void (*cb)(unsigned int, void *), enum cb_flags flags, void *udata);
extern void qemu_plugin_register_vcpu_insn_exec_inline(
    struct qemu_plugin_insn *insn, enum inline_op op, void *ptr, uint64_t imm);
extern void qemu_plugin_register_atexit_cb(plugin_id id, void (*cb)(plugin_id, void *), void *udata);
extern void qemu_plugin_outs(const char *s);

__attribute__((visibility("default"))) int qemu_plugin_version = 1;

#define MAX_WINDOWS 65536
static uint64_t executed;          /* every guest instruction, inline-incremented */
static uint64_t start_addr = UINT64_MAX, end_addr = UINT64_MAX;
static uint64_t opened_at;
static bool open_window;
static uint64_t windows[MAX_WINDOWS];
static size_t n_windows;

static void on_start(unsigned int vcpu, void *udata)
{
    (void)vcpu; (void)udata;
    opened_at = executed;
    open_window = true;
}

static void on_end(unsigned int vcpu, void *udata)
{
    (void)vcpu; (void)udata;
    if (open_window && n_windows < MAX_WINDOWS) {
        windows[n_windows++] = executed - opened_at;
    }
    open_window = false;
}

static void on_translate(plugin_id id, struct qemu_plugin_tb *tb)
{
    (void)id;
    size_t n = qemu_plugin_tb_n_insns(tb);
    for (size_t i = 0; i < n; i++) {
        struct qemu_plugin_insn *insn = qemu_plugin_tb_get_insn(tb, i);
        uint64_t pc = qemu_plugin_insn_vaddr(insn);
        /* Marker callbacks run before the instruction's own count is added. */
        if (pc == start_addr) {
            qemu_plugin_register_vcpu_insn_exec_cb(insn, on_start, CB_NO_REGS, NULL);
        } else if (pc == end_addr) {
            qemu_plugin_register_vcpu_insn_exec_cb(insn, on_end, CB_NO_REGS, NULL);
        }
        qemu_plugin_register_vcpu_insn_exec_inline(insn, INLINE_ADD_U64, &executed, 1);
    }
}

static void on_exit_cb(plugin_id id, void *udata)
{
    (void)id; (void)udata;
    char line[64];
    for (size_t k = 0; k < n_windows; k++) {
        snprintf(line, sizeof line, "window %zu %" PRIu64 "\n", k, windows[k]);
        qemu_plugin_outs(line);
    }
    snprintf(line, sizeof line, "total %" PRIu64 "\n", executed);
    qemu_plugin_outs(line);
}

__attribute__((visibility("default"))) int qemu_plugin_install(
    plugin_id id, const void *info, int argc, char **argv)
{
    (void)info;
    for (int i = 0; i < argc; i++) {
        if (strncmp(argv[i], "start=", 6) == 0) {
            start_addr = strtoull(argv[i] + 6, NULL, 0) & ~1ULL; /* Thumb bit */
        } else if (strncmp(argv[i], "end=", 4) == 0) {
            end_addr = strtoull(argv[i] + 4, NULL, 0) & ~1ULL;
        }
    }
    if (start_addr == UINT64_MAX || end_addr == UINT64_MAX) {
        fprintf(stderr, "icount plugin: need start=ADDR,end=ADDR\n");
        return -1;
    }
    qemu_plugin_register_vcpu_tb_trans_cb(id, on_translate);
    qemu_plugin_register_atexit_cb(id, on_exit_cb, NULL);
    return 0;
}
