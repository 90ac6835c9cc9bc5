/*
 * C test of the dsrnet C ABI (ffi/include/dsrnet.h), linked against libdsrnet_ffi.a.
 *
 *   test_decide <model.dsr> <golden.txt>
 *
 * 1. Loads the model in place from a 16-aligned buffer, rebuilds every observation of the
 *    golden file (deploy/golden: raw inputs as IEEE-754 bit patterns), decides through the
 *    C ABI and checks input hash, action, fallback and every Q-value's bits against the
 *    golden decision: dsr_model_n_actions() of them (9 for action set 1, 17 for set 2), from
 *    dsr_decide_q, whose DsrDecision must also equal dsr_decide's. Then decides again with
 *    dsr_decide_guarded and dsr_guard_pathway_v1(): the guarded action must equal the golden
 *    file's "guard" line, out->q and out->fallback dsr_decide's, *out_policy_action
 *    dsr_decide's action. Prints its own decision and guard lines ("out ...", the model's
 *    count of Q-values; "guard <case> <action> <overridden 0|1>") so the host tool can
 *    compare too.
 * 2. Bad input: corrupt, truncated and foreign bytes; NULL pointers in every position;
 *    small or misaligned storage; a Q-value buffer one float short; unaligned model bytes
 *    (in place refused, copy load works and decides identically); bad entity kinds; too many
 *    entities; a NULL or invalid guard (nothing written).
 *
 * Exits 0 only when every check passed; the last line is "c_abi: N passed, M failed".
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dsrnet.h"

#define MAX_CASES 256
#define MAX_CASE_ENTITIES DSR_MAX_INPUT_ENTITIES

static int passed, failed;

static void check(int ok, const char *what) {
    if (ok) {
        passed++;
    } else {
        failed++;
        printf("FAIL: %s\n", what);
    }
}

static void check_code(int32_t got, int32_t want, const char *what) {
    if (got == want) {
        passed++;
    } else {
        failed++;
        printf("FAIL: %s: got %d (%s), want %d (%s)\n", what, got, dsr_error_message(got), want,
               dsr_error_message(want));
    }
}

/* Static, suitably aligned storage: what a flight-controller task would use. */
static _Alignas(DSR_STORAGE_ALIGN) unsigned char model_mem[DSR_MODEL_STORAGE_BYTES];
static _Alignas(DSR_STORAGE_ALIGN) unsigned char copy_model_mem[DSR_MODEL_STORAGE_BYTES];
static _Alignas(DSR_STORAGE_ALIGN) unsigned char scratch_mem[DSR_SCRATCH_STORAGE_BYTES];

typedef struct {
    DsrOwnState own;
    DsrEntity entities[MAX_CASE_ENTITIES];
    size_t n;
    uint32_t hash;
    uint32_t action, fallback;
    uint32_t q_bits[DSR_MAX_ACTIONS];
    size_t n_q; /* Q-values on the golden line: the model's action count */
    int has_out;
    uint32_t guard_action; /* the golden "guard" line, if has_guard */
    uint32_t guard_overridden;
    int has_guard;
} Case;

static Case cases[MAX_CASES];
static size_t n_cases;

static float from_bits(uint32_t b) {
    float f;
    memcpy(&f, &b, sizeof f);
    return f;
}

static uint32_t to_bits(float f) {
    uint32_t b;
    memcpy(&b, &f, sizeof b);
    return b;
}

/* FNV-1a over little-endian words: the same input hash as dsrnet-deploy-fixtures. */
typedef struct { uint32_t h; } Fnv;
static void fnv_word(Fnv *f, uint32_t w) {
    for (int i = 0; i < 4; i++) {
        f->h ^= (w >> (8 * i)) & 0xFFu;
        f->h *= 0x01000193u;
    }
}

static uint32_t input_hash(const Case *c) {
    Fnv f = {0x811C9DC5u};
    for (int i = 0; i < 3; i++) fnv_word(&f, to_bits(c->own.vel_mps[i]));
    for (int i = 0; i < 3; i++) fnv_word(&f, to_bits(c->own.goal_rel_m[i]));
    for (int i = 0; i < 6; i++) fnv_word(&f, to_bits(c->own.wall_clearance_m[i]));
    fnv_word(&f, to_bits(c->own.radius_m));
    fnv_word(&f, (uint32_t)c->n);
    for (size_t j = 0; j < c->n; j++) {
        const DsrEntity *e = &c->entities[j];
        fnv_word(&f, e->kind);
        for (int i = 0; i < 3; i++) fnv_word(&f, to_bits(e->rel_pos_m[i]));
        for (int i = 0; i < 3; i++) fnv_word(&f, to_bits(e->rel_vel_mps[i]));
        fnv_word(&f, to_bits(e->radius_m));
    }
    return f.h;
}

static unsigned char *read_file(const char *path, size_t *len) {
    FILE *fp = fopen(path, "rb");
    if (!fp) return NULL;
    if (fseek(fp, 0, SEEK_END) != 0) { fclose(fp); return NULL; }
    long n = ftell(fp);
    if (n < 0 || fseek(fp, 0, SEEK_SET) != 0) { fclose(fp); return NULL; }
    /* 16-aligned and one spare block, so the same bytes can also be placed misaligned. */
    size_t cap = ((size_t)n + 32 + 15) / 16 * 16;
    unsigned char *buf = aligned_alloc(16, cap);
    if (buf && fread(buf, 1, (size_t)n, fp) != (size_t)n) { free(buf); buf = NULL; }
    fclose(fp);
    *len = (size_t)n;
    return buf;
}

/* The fields of an "out" line after the word: "<case> <hash> <action> <fallback> <q bits>..",
 * at most DSR_MAX_ACTIONS Q-values, however many the model has. Returns 0 on success. */
static int parse_out(const char *s, unsigned *idx, Case *c) {
    static const int base[4] = {10, 16, 10, 10};
    unsigned long field[4];
    char *end;
    for (int i = 0; i < 4; i++) {
        field[i] = strtoul(s, &end, base[i]);
        if (end == s || field[i] > 0xFFFFFFFFul) return -1;
        s = end;
    }
    size_t n = 0;
    for (;;) {
        while (*s == ' ' || *s == '\t') s++;
        if (*s == '\0' || *s == '\n' || *s == '\r') break;
        if (n == DSR_MAX_ACTIONS) return -1;
        unsigned long b = strtoul(s, &end, 16);
        if (end == s || b > 0xFFFFFFFFul) return -1;
        c->q_bits[n++] = (uint32_t)b;
        s = end;
    }
    if (n == 0) return -1;
    *idx = (unsigned)field[0];
    c->hash = (uint32_t)field[1];
    c->action = (uint32_t)field[2];
    c->fallback = (uint32_t)field[3];
    c->n_q = n;
    return 0;
}

/* Parses the golden file's "in", "ent", "out" and "guard" lines (a case's guard line after its
 * out line); returns 0 on success. */
static int parse_golden(const char *path) {
    FILE *fp = fopen(path, "r");
    if (!fp) { printf("cannot open %s\n", path); return -1; }
    char line[1024];
    Case *cur = NULL;
    size_t ent = 0;
    while (fgets(line, sizeof line, fp)) {
        unsigned idx, b[13], n, kind;
        if (sscanf(line, "in %u own %x %x %x %x %x %x %x %x %x %x %x %x %x n %u", &idx, &b[0],
                   &b[1], &b[2], &b[3], &b[4], &b[5], &b[6], &b[7], &b[8], &b[9], &b[10], &b[11],
                   &b[12], &n) == 15) {
            if (idx != n_cases || idx >= MAX_CASES || n > MAX_CASE_ENTITIES) goto bad;
            cur = &cases[n_cases++];
            for (int i = 0; i < 3; i++) cur->own.vel_mps[i] = from_bits(b[i]);
            for (int i = 0; i < 3; i++) cur->own.goal_rel_m[i] = from_bits(b[3 + i]);
            for (int i = 0; i < 6; i++) cur->own.wall_clearance_m[i] = from_bits(b[6 + i]);
            cur->own.radius_m = from_bits(b[12]);
            cur->n = n;
            ent = 0;
        } else if (sscanf(line, "ent %u %x %x %x %x %x %x %x", &kind, &b[0], &b[1], &b[2], &b[3],
                          &b[4], &b[5], &b[6]) == 8) {
            if (!cur || ent >= cur->n) goto bad;
            DsrEntity *e = &cur->entities[ent++];
            e->kind = kind;
            for (int i = 0; i < 3; i++) e->rel_pos_m[i] = from_bits(b[i]);
            for (int i = 0; i < 3; i++) e->rel_vel_mps[i] = from_bits(b[3 + i]);
            e->radius_m = from_bits(b[6]);
        } else if (strncmp(line, "out ", 4) == 0) {
            if (!cur || ent != cur->n || parse_out(line + 4, &idx, cur) != 0 || idx + 1 != n_cases)
                goto bad;
            cur->has_out = 1;
        } else if (strncmp(line, "guard ", 6) == 0) {
            unsigned action, overridden;
            char extra;
            if (sscanf(line, "guard %u %u %u %c", &idx, &action, &overridden, &extra) != 3 ||
                !cur || !cur->has_out || cur->has_guard || idx + 1 != n_cases || overridden > 1)
                goto bad;
            cur->guard_action = action;
            cur->guard_overridden = overridden;
            cur->has_guard = 1;
        }
    }
    fclose(fp);
    return n_cases > 0 ? 0 : -1;
bad:
    printf("malformed golden file near: %s", line);
    fclose(fp);
    return -1;
}

static int same_decision(const DsrDecision *a, const DsrDecision *b) {
    if (a->action != b->action || a->fallback != b->fallback) return 0;
    for (int i = 0; i < DSR_N_ACTIONS; i++)
        if (to_bits(a->q[i]) != to_bits(b->q[i])) return 0;
    return 1;
}

static int same_q(const float *a, const float *b, size_t n) {
    for (size_t i = 0; i < n; i++)
        if (to_bits(a[i]) != to_bits(b[i])) return 0;
    return 1;
}

/* The fixed nine of DsrDecision.q: the model's first nine Q-values (all of a set-1 model's). */
static size_t fixed_q_len(size_t n_actions) {
    return n_actions < DSR_N_ACTIONS ? n_actions : DSR_N_ACTIONS;
}

static void golden_checks(const DsrModel *model, DsrScratch *scratch) {
    int matched = 0, guard_matched = 0, guard_overridden = 0, golden_guards = 0;
    const DsrGuard guard = dsr_guard_pathway_v1();
    for (size_t i = 0; i < n_cases; i++) golden_guards += cases[i].has_guard;
    size_t n_actions = dsr_model_n_actions(model);
    check(n_actions > 0 && n_actions <= DSR_MAX_ACTIONS,
          "model's action count within DSR_MAX_ACTIONS");
    if (n_actions == 0 || n_actions > DSR_MAX_ACTIONS) return;
    for (size_t i = 0; i < n_cases; i++) {
        const Case *c = &cases[i];
        const DsrEntity *ents = c->n ? c->entities : NULL;
        DsrDecision d, plain;
        float q[DSR_MAX_ACTIONS];
        int32_t code = dsr_decide_q(model, scratch, &c->own, ents, c->n, &d, q, DSR_MAX_ACTIONS);
        char what[96];
        snprintf(what, sizeof what, "case %zu: dsr_decide_q status", i);
        check_code(code, DSR_OK, what);
        if (code != DSR_OK) continue;
        snprintf(what, sizeof what, "case %zu: dsr_decide status", i);
        check_code(dsr_decide(model, scratch, &c->own, ents, c->n, &plain), DSR_OK, what);
        snprintf(what, sizeof what, "case %zu: dsr_decide_q's decision is dsr_decide's", i);
        check(same_decision(&d, &plain) && same_q(d.q, q, fixed_q_len(n_actions)), what);
        uint32_t h = input_hash(c);
        printf("out %zu %08x %u %u", i, h, d.action, d.fallback);
        for (size_t k = 0; k < n_actions; k++) printf(" %08x", to_bits(q[k]));
        printf("\n");
        int ok = c->has_out && c->n_q == n_actions && h == c->hash && d.action == c->action &&
                 d.fallback == c->fallback;
        for (size_t k = 0; ok && k < n_actions; k++) ok = to_bits(q[k]) == c->q_bits[k];
        snprintf(what, sizeof what, "case %zu: decision equals the golden one bit for bit", i);
        check(ok, what);
        matched += ok;

        /* The same decision through the boundary guard. */
        DsrDecision g = {.action = 99, .fallback = 99};
        uint32_t policy = 99;
        code = dsr_decide_guarded(model, scratch, &guard, &c->own, ents, c->n, &g, &policy);
        snprintf(what, sizeof what, "case %zu: dsr_decide_guarded status", i);
        check_code(code, DSR_OK, what);
        if (code != DSR_OK) continue;
        snprintf(what, sizeof what, "case %zu: guarded q and fallback are dsr_decide's", i);
        check(g.fallback == plain.fallback && same_q(g.q, plain.q, DSR_N_ACTIONS), what);
        snprintf(what, sizeof what, "case %zu: *out_policy_action is dsr_decide's action", i);
        check(policy == plain.action, what);
        snprintf(what, sizeof what, "case %zu: guarded action is one of the model's", i);
        check(g.action < n_actions, what);
        uint32_t overridden = g.action != policy;
        printf("guard %zu %u %u\n", i, g.action, overridden);
        guard_overridden += (int)overridden;
        if (golden_guards > 0) {
            int gok = c->has_guard && g.action == c->guard_action &&
                      overridden == c->guard_overridden;
            snprintf(what, sizeof what, "case %zu: guard line equals the golden one", i);
            check(gok, what);
            guard_matched += gok;
        }
    }
    printf("c_abi golden: %d of %zu cases bit-exact, %zu Q-values each\n", matched, n_cases,
           n_actions);
    if (golden_guards > 0)
        printf("c_abi guard: %d of %zu guard lines equal the golden ones, %d overridden\n",
               guard_matched, n_cases, guard_overridden);
    else
        printf("c_abi guard: no guard lines in the golden file, %d overridden\n",
               guard_overridden);
}

static void bad_input_checks(const unsigned char *bytes, size_t len, const DsrModel *model,
                             DsrScratch *scratch) {
    const DsrModel *m = NULL;
    unsigned char *copy = aligned_alloc(16, (len + 32 + 15) / 16 * 16);
    if (!copy) { check(0, "allocate a copy of the model"); return; }
    char msg[256];

    /* Corrupt bytes: one flipped bit in the middle, a foreign magic, truncation. */
    memcpy(copy, bytes, len);
    copy[len / 2] ^= 0x10;
    check_code(dsr_model_load(copy, len, model_mem, sizeof model_mem, &m), DSR_ERR_MODEL_CHECKSUM,
               "flipped bit -> checksum error");
    check(m == NULL, "out_model untouched on error");
    int32_t code = dsr_model_check(copy, len, msg, sizeof msg);
    printf("dsr_model_check(corrupt): %d %s: %s\n", code, dsr_error_message(code), msg);
    check(code == DSR_ERR_MODEL_CHECKSUM && strlen(msg) > 10, "model check explains the rejection");
    memcpy(copy, bytes, len);
    memcpy(copy, "ELF\x7f", 4);
    check_code(dsr_model_load(copy, len, model_mem, sizeof model_mem, &m), DSR_ERR_MODEL_BAD_MAGIC,
               "foreign bytes -> bad magic");
    check_code(dsr_model_load(bytes, len - 1, model_mem, sizeof model_mem, &m),
               DSR_ERR_MODEL_TRUNCATED, "truncated file");
    check_code(dsr_model_load(bytes, 0, model_mem, sizeof model_mem, &m), DSR_ERR_MODEL_TRUNCATED,
               "empty file");

    /* NULL pointers, small and misaligned storage. */
    check_code(dsr_model_load(NULL, len, model_mem, sizeof model_mem, &m), DSR_ERR_NULL_POINTER,
               "NULL bytes");
    check_code(dsr_model_load(bytes, len, NULL, sizeof model_mem, &m), DSR_ERR_NULL_POINTER,
               "NULL storage");
    check_code(dsr_model_load(bytes, len, model_mem, sizeof model_mem, NULL), DSR_ERR_NULL_POINTER,
               "NULL out_model");
    check_code(dsr_model_load(bytes, len, model_mem, dsr_model_size() - 1, &m),
               DSR_ERR_STORAGE_TOO_SMALL, "storage one byte short");
    check_code(dsr_model_load(bytes, len, model_mem + 1, sizeof model_mem - 1, &m),
               DSR_ERR_STORAGE_MISALIGNED, "misaligned storage");
    DsrScratch *s = NULL;
    check_code(dsr_scratch_init(NULL, sizeof scratch_mem, &s), DSR_ERR_NULL_POINTER,
               "NULL scratch storage");
    check_code(dsr_scratch_init(scratch_mem, 16, &s), DSR_ERR_STORAGE_TOO_SMALL,
               "scratch storage too small");
    check(m == NULL && s == NULL, "outputs untouched on errors");

    const Case *c = &cases[3 % n_cases];
    DsrDecision d, ref;
    check_code(dsr_decide(model, scratch, &c->own, c->entities, c->n, &ref), DSR_OK,
               "reference decision");
    check_code(dsr_decide(NULL, scratch, &c->own, c->entities, c->n, &d), DSR_ERR_NULL_POINTER,
               "decide: NULL model");
    check_code(dsr_decide(model, NULL, &c->own, c->entities, c->n, &d), DSR_ERR_NULL_POINTER,
               "decide: NULL scratch");
    check_code(dsr_decide(model, scratch, NULL, c->entities, c->n, &d), DSR_ERR_NULL_POINTER,
               "decide: NULL own state");
    check_code(dsr_decide(model, scratch, &c->own, NULL, 2, &d), DSR_ERR_NULL_POINTER,
               "decide: NULL entities with n > 0");
    check_code(dsr_decide(model, scratch, &c->own, c->entities, c->n, NULL), DSR_ERR_NULL_POINTER,
               "decide: NULL out");
    check_code(dsr_decide(model, scratch, &c->own, NULL, 0, &d), DSR_OK,
               "decide: NULL entities with n = 0");

    /* Bad entity kind, too many entities. */
    static DsrEntity many[DSR_MAX_INPUT_ENTITIES + 1];
    for (size_t i = 0; i < DSR_MAX_INPUT_ENTITIES + 1; i++) many[i] = c->entities[i % (c->n ? c->n : 1)];
    if (c->n == 0) many[0].kind = DSR_KIND_UAV;
    many[1].kind = 7;
    check_code(dsr_decide(model, scratch, &c->own, many, 2, &d), DSR_ERR_BAD_ENTITY_KIND,
               "entity kind 7");
    many[1].kind = DSR_KIND_OBSTACLE;
    check_code(dsr_decide(model, scratch, &c->own, many, DSR_MAX_INPUT_ENTITIES + 1, &d),
               DSR_ERR_TOO_MANY_ENTITIES, "one entity above DSR_MAX_INPUT_ENTITIES");
    check_code(dsr_decide(model, scratch, &c->own, many, DSR_MAX_INPUT_ENTITIES, &d), DSR_OK,
               "exactly DSR_MAX_INPUT_ENTITIES entities");

    /* A NaN observation is not an error: hover with a reason. */
    DsrOwnState nan_own = c->own;
    nan_own.goal_rel_m[1] = from_bits(0x7fc00000u);
    check_code(dsr_decide(model, scratch, &nan_own, c->entities, c->n, &d), DSR_OK, "NaN input");
    check(d.action == 0 && d.fallback == DSR_FALLBACK_NON_FINITE_OWN_STATE, "NaN input hovers");
    printf("fallback: %s\n", dsr_fallback_message(d.fallback));

    /* The guarded decision: NULL in every position, invalid guards (nothing written), a NULL
       policy action (allowed). */
    const DsrGuard guard = dsr_guard_pathway_v1();
    check(guard.v_max_mps == 2.0f && guard.a_max_mps2 == 4.0f && guard.dt_s == 0.1f &&
              guard.margin_m == 0.05f,
          "dsr_guard_pathway_v1 is 2 m/s, 4 m/s^2, 0.1 s, 5 cm");
    DsrDecision gd, gref;
    uint32_t policy = 99;
    check_code(dsr_decide_guarded(model, scratch, &guard, &c->own, c->entities, c->n, &gref,
                                  &policy),
               DSR_OK, "reference guarded decision");
    check(policy == ref.action, "guarded: policy action is dsr_decide's");
    const DsrDecision untouched_g = {.action = 99, .fallback = 99};
    uint32_t p = 99;
    gd = untouched_g;
    check_code(dsr_decide_guarded(model, scratch, NULL, &c->own, c->entities, c->n, &gd, &p),
               DSR_ERR_NULL_POINTER, "decide_guarded: NULL guard");
    check_code(dsr_decide_guarded(NULL, scratch, &guard, &c->own, c->entities, c->n, &gd, &p),
               DSR_ERR_NULL_POINTER, "decide_guarded: NULL model");
    check_code(dsr_decide_guarded(model, NULL, &guard, &c->own, c->entities, c->n, &gd, &p),
               DSR_ERR_NULL_POINTER, "decide_guarded: NULL scratch");
    check_code(dsr_decide_guarded(model, scratch, &guard, NULL, c->entities, c->n, &gd, &p),
               DSR_ERR_NULL_POINTER, "decide_guarded: NULL own state");
    check_code(dsr_decide_guarded(model, scratch, &guard, &c->own, NULL, 2, &gd, &p),
               DSR_ERR_NULL_POINTER, "decide_guarded: NULL entities with n > 0");
    check_code(dsr_decide_guarded(model, scratch, &guard, &c->own, c->entities, c->n, NULL, &p),
               DSR_ERR_NULL_POINTER, "decide_guarded: NULL out");
    DsrGuard bad_guards[4];
    for (int k = 0; k < 4; k++) bad_guards[k] = guard;
    bad_guards[0].dt_s = 0.0f;                       /* not > 0 */
    bad_guards[1].margin_m = from_bits(0x7fc00000u); /* NaN */
    bad_guards[2].v_max_mps = -2.0f;                 /* negative */
    bad_guards[3].a_max_mps2 = 1e-4f;                /* 200,000 braking steps */
    for (int k = 0; k < 4; k++) {
        char what[96];
        snprintf(what, sizeof what, "decide_guarded: invalid guard %d -> DSR_ERR_BAD_GUARD", k);
        check_code(dsr_decide_guarded(model, scratch, &bad_guards[k], &c->own, c->entities, c->n,
                                      &gd, &p),
                   DSR_ERR_BAD_GUARD, what);
    }
    int g_written = p != 99 || gd.action != untouched_g.action ||
                    gd.fallback != untouched_g.fallback ||
                    !same_q(gd.q, untouched_g.q, DSR_N_ACTIONS);
    check(!g_written, "decide_guarded errors: neither out nor *out_policy_action written");
    check(strcmp(dsr_error_message(DSR_ERR_BAD_GUARD), "unknown status code") != 0,
          "DSR_ERR_BAD_GUARD has a message");
    check_code(dsr_decide_guarded(model, scratch, &guard, &c->own, c->entities, c->n, &gd, NULL),
               DSR_OK, "decide_guarded: NULL out_policy_action is allowed");
    check(same_decision(&gd, &gref), "decide_guarded without the policy action: same decision");

    /* Q-value buffers: one float short is refused with nothing written; a larger one is
       written up to the model's count only; NULL is reported. */
    size_t n_actions = dsr_model_n_actions(model);
    float q[DSR_MAX_ACTIONS + 1], ref_q[DSR_MAX_ACTIONS];
    const float sentinel = 7.0f;
    for (size_t k = 0; k < DSR_MAX_ACTIONS + 1; k++) q[k] = sentinel;
    DsrDecision untouched = {.action = 99, .fallback = 99}, dq = untouched;
    check_code(dsr_decide_q(model, scratch, &c->own, c->entities, c->n, &dq, q,
                            n_actions ? n_actions - 1 : 0),
               DSR_ERR_Q_BUFFER_TOO_SMALL, "Q-value buffer one float short");
    int written = dq.action != untouched.action || dq.fallback != untouched.fallback;
    for (size_t k = 0; k < DSR_MAX_ACTIONS + 1; k++)
        written |= to_bits(q[k]) != to_bits(sentinel);
    check(!written, "short Q-value buffer: neither the decision nor the buffer written");
    check_code(dsr_decide_q(model, scratch, &c->own, c->entities, c->n, &dq, NULL, DSR_MAX_ACTIONS),
               DSR_ERR_NULL_POINTER, "decide_q: NULL Q-value buffer");
    check_code(dsr_decide_q(model, scratch, &c->own, c->entities, c->n, &dq, q,
                            DSR_MAX_ACTIONS + 1),
               DSR_OK, "Q-value buffer larger than the model's count");
    int tail_kept = 1;
    for (size_t k = n_actions; k < DSR_MAX_ACTIONS + 1; k++)
        tail_kept &= to_bits(q[k]) == to_bits(sentinel);
    check(tail_kept, "Q-values past the model's count left as they were");
    check(same_decision(&dq, &ref) && same_q(dq.q, q, fixed_q_len(n_actions)),
          "decide_q agrees with the reference decision");
    memcpy(ref_q, q, sizeof ref_q);

    /* Unaligned bytes: in place refused, copy load accepted and identical. */
    memcpy(copy + 1, bytes, len);
    check_code(dsr_model_load(copy + 1, len, model_mem, sizeof model_mem, &m),
               DSR_ERR_MODEL_UNALIGNED, "unaligned bytes, in place");
    size_t n_weights = 0;
    check_code(dsr_weights_len(copy + 1, len, &n_weights), DSR_OK, "weights length");
    float *weights = malloc(n_weights * sizeof *weights);
    check_code(dsr_model_load_copy(copy + 1, len, weights, n_weights - 1, copy_model_mem,
                                   sizeof copy_model_mem, &m),
               DSR_ERR_WEIGHTS_BUFFER_TOO_SMALL, "weights buffer one float short");
    check_code(dsr_model_load_copy(copy + 1, len, weights, n_weights, copy_model_mem,
                                   sizeof copy_model_mem, &m),
               DSR_OK, "copy load of unaligned bytes");
    free(copy); /* the copy-loaded model no longer needs the file bytes */
    if (m) {
        check(dsr_model_param_count(m) == dsr_model_param_count(model), "same parameter count");
        check(dsr_model_n_actions(m) == n_actions, "same action count");
        check_code(dsr_decide_q(m, scratch, &c->own, c->entities, c->n, &d, q, DSR_MAX_ACTIONS),
                   DSR_OK, "decide with the copied model");
        check(same_decision(&d, &ref) && same_q(q, ref_q, n_actions),
              "copied model decides like the in-place one, every Q-value");
    }
    free(weights);

    check(strcmp(dsr_error_message(-12345), "unknown status code") == 0, "unknown code message");
}

int main(int argc, char **argv) {
    if (argc != 3) {
        fprintf(stderr, "usage: %s <model.dsr> <golden.txt>\n", argv[0]);
        return 2;
    }
    size_t len = 0;
    unsigned char *bytes = read_file(argv[1], &len);
    if (!bytes) { fprintf(stderr, "cannot read %s\n", argv[1]); return 2; }
    if (parse_golden(argv[2]) != 0) return 2;

    check(dsr_abi_version() == DSR_ABI_VERSION, "ABI version");
    check(dsr_model_size() <= sizeof model_mem && dsr_scratch_size() <= sizeof scratch_mem,
          "storage maxima hold the real sizes");
    printf("c_abi sizes: model %zu (align %zu), scratch %zu (align %zu)\n", dsr_model_size(),
           dsr_model_align(), dsr_scratch_size(), dsr_scratch_align());

    const DsrModel *model = NULL;
    DsrScratch *scratch = NULL;
    int32_t code = dsr_model_load(bytes, len, model_mem, sizeof model_mem, &model);
    check_code(code, DSR_OK, "in-place load of the golden model");
    check_code(dsr_scratch_init(scratch_mem, sizeof scratch_mem, &scratch), DSR_OK, "scratch init");
    if (code == DSR_OK && scratch) {
        printf("c_abi model: %zu parameters, %zu actions\n", dsr_model_param_count(model),
               dsr_model_n_actions(model));
        golden_checks(model, scratch);
        bad_input_checks(bytes, len, model, scratch);
    }
    free(bytes);
    printf("c_abi: %d passed, %d failed\n", passed, failed);
    return failed == 0 && passed > 0 ? 0 : 1;
}
