/*
 * A plain C baseline for every finite task of qjax's benchmark: the task's
 * default learner (Q-learning or Sarsa on one table) as a straightforward
 * loop over a table of outcomes, one Q table per seed, seeds dealt
 * round-robin over POSIX threads (c_learner.h).
 *
 * The task is not written here: bench.py writes its outcome table to a file
 * from qjax's own model of it (the FiniteParams of a finite task, Taxi's
 * and Sutton & Barto's grids, or the table of qjax.mdp(task), FrozenLake's,
 * CliffWalking's, ...), so this one loop steps each of them as qjax does.
 * From row s under action a in phase p the k-th outcome has cumulative
 * probability cumulative[p][s][a][k] and leads to next_row, paying reward and
 * ending the episode where done; a uniform draw u on a 2**-24 grid takes the
 * first outcome whose cumulative probability exceeds u (Gymnasium's
 * categorical_sample), as qjax's FiniteEnv does. Phases (the blocking and
 * shortcut mazes' moving walls) are used from their first step on; a task
 * that restarts itself (those mazes) ends only the value target at a
 * termination, not the episode. A legal-action mask (Taxi's) limits
 * exploration and the max to the legal actions.
 *
 * The file (native byte order), written by bench.py's _finite_table():
 *   int32 magic 0x51544142, P, S, A, K, has_legal, restarts, 0
 *   int32 phase_starts[P]
 *   float32 initial[S]                (cumulative start probabilities)
 *   float32 cumulative[P][S][A][K]
 *   int32 last[P][S][A]               (the last outcome of probability > 0)
 *   int32 next_row[P][S][A][K]
 *   float32 reward[P][S][A][K]
 *   uint8 done[P][S][A][K]
 *   uint8 legal[S][A]                 (only if has_legal)
 *
 * Build and run:
 *
 *     cc -O2 -march=native -pthread c_loop_finite.c -lm -o c_loop_finite
 *     ./c_loop_finite NUM_SEEDS NUM_THREADS --table FILE [learner options]
 *
 * It prints one JSON line (see c_learner.h): transitions, the training's wall
 * time (thread start to join) and the mean return of the last 100 episodes.
 */

#define NUM_ACTIONS_MAX 64

#include "c_learner.h"

/* --- the table ---------------------------------------------------------- */

static int P, S, A, K, RESTARTS;
static int32_t *PHASE_STARTS, *LAST, *NEXT_ROW;
static float *INITIAL, *CUMULATIVE, *REWARD;
static unsigned char *DONE, *LEGAL; /* LEGAL NULL: every action */
static const char *TABLE_PATH;

static int task_option(const char *name, const char *value) {
    if (strcmp(name, "--table")) return 0;
    TABLE_PATH = value;
    return 1;
}

static void *read_array(FILE *f, size_t count, size_t size) {
    void *data = malloc(count * size > 0 ? count * size : 1);
    if (data && fread(data, size, count, f) != count) {
        free(data);
        return NULL;
    }
    return data;
}

static int task_ready(void) {
    FILE *f = TABLE_PATH ? fopen(TABLE_PATH, "rb") : NULL;
    if (!f) {
        fprintf(stderr, "c_loop_finite: --table FILE is needed and must exist\n");
        return 0;
    }
    int32_t head[8];
    int ok = fread(head, sizeof head[0], 8, f) == 8 && head[0] == 0x51544142;
    if (ok) {
        P = head[1], S = head[2], A = head[3], K = head[4], RESTARTS = head[6];
        ok = P >= 1 && S >= 1 && A >= 1 && A <= NUM_ACTIONS_MAX && K >= 1;
    }
    size_t cells = (size_t)P * S * A;
    if (ok) {
        PHASE_STARTS = read_array(f, (size_t)P, sizeof(int32_t));
        INITIAL = read_array(f, (size_t)S, sizeof(float));
        CUMULATIVE = read_array(f, cells * K, sizeof(float));
        LAST = read_array(f, cells, sizeof(int32_t));
        NEXT_ROW = read_array(f, cells * K, sizeof(int32_t));
        REWARD = read_array(f, cells * K, sizeof(float));
        DONE = read_array(f, cells * K, 1);
        LEGAL = head[5] ? read_array(f, (size_t)S * A, 1) : NULL;
        ok = PHASE_STARTS && INITIAL && CUMULATIVE && LAST && NEXT_ROW && REWARD &&
             DONE && (LEGAL || !head[5]);
    }
    fclose(f);
    if (!ok) fprintf(stderr, "c_loop_finite: %s is not a whole table\n", TABLE_PATH);
    return ok;
}

/* The first index whose cumulative probability exceeds u, at most last. */
static inline int draw(const float *cumulative, int count, int last, float u) {
    int index = 0;
    for (int k = 0; k < count; k++) index += cumulative[k] <= u;
    return index < last ? index : last;
}

static inline const unsigned char *legal_of(int row) {
    return LEGAL ? LEGAL + (size_t)row * A : NULL;
}

/* --- one seed ------------------------------------------------------------- */

static void train_seed(uint64_t seed, totals_t *out) {
    rng_t rng = {seed};
    float *q = calloc((size_t)S * A, sizeof *q);
    if (!q) {
        fprintf(stderr, "out of memory\n");
        exit(1);
    }
    for (int episode = 0; episode < LEARNER.max_episodes; episode++) {
        double explore = rate(episode, LEARNER.min_explore, LEARNER.max_explore);
        float lr = (float)rate(episode, LEARNER.min_learning, LEARNER.max_learning);
        int s = draw(INITIAL, S, S - 1, rng_uniform24(&rng));
        int action = epsilon_greedy(q + (size_t)s * A, legal_of(s), A, explore, &rng);
        int phase = 0;
        double episode_return = 0.0;

        for (int t = 0; LEARNER.horizon == 0 || t < LEARNER.horizon; t++) {
            while (phase + 1 < P && t >= PHASE_STARTS[phase + 1]) phase++;
            size_t at = ((size_t)phase * S + s) * A + action;
            int k = draw(CUMULATIVE + at * K, K, LAST[at], rng_uniform24(&rng));
            int next = NEXT_ROW[at * K + k];
            float reward = REWARD[at * K + k];
            int terminated = DONE[at * K + k];
            int truncated = LEARNER.horizon && t + 1 >= LEARNER.horizon;
            episode_return += reward;
            out->steps++;

            const float *row = q + (size_t)next * A;
            int next_action = 0;
            float value;
            if (LEARNER.sarsa) { /* chosen before the update, as qjax does */
                next_action = epsilon_greedy(row, legal_of(next), A, explore, &rng);
                value = row[next_action];
            } else {
                value = row_max(row, legal_of(next), A);
            }
            float discount = LEARNER.textbook && terminated ? 0.0f : LEARNER.discount;
            float *cell = q + (size_t)s * A + action;
            *cell += lr * (reward + discount * value - *cell);

            /* A task that restarts itself goes on from its start row. */
            if ((terminated && !RESTARTS) || truncated) break;
            s = next;
            action = LEARNER.sarsa
                         ? next_action
                         : epsilon_greedy(row, legal_of(next), A, explore, &rng);
        }
        out->episodes++;
        if (scored(episode)) {
            out->last_return += episode_return;
            out->last_count++;
        }
    }
    free(q);
}

int main(int argc, char **argv) { return learner_main(argc, argv, "c_loop_finite"); }
