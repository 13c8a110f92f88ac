/*
 * A plain C baseline for MountainCar-v0 in qjax's benchmark: the learner of
 * a qjax config (c_learner.h; bench.py passes its settings) on gymnax's
 * MountainCar, the one qjax steps, in float32 as gymnax computes it, with
 * the car's (position, velocity) seen through one of qjax's two features:
 *
 * - a grid (--mode grid, MountainCar-v0's default 80 x 80 buckets): each
 *   value's bucket is the number of qjax's bucket edges at or below it
 *   (config.bucket_edges, the float32 values where the article's index
 *   steps up, passed as --edges0/--edges1), 0 at or below the low bound and
 *   the last bucket at or above the high one, the row their row-major index;
 * - tiles (--mode tiles, e.g. the "mountaincar-tiles" preset, 16 tilings of
 *   12 x 12): qjax.features.tile_rows, tiling j displaced by
 *   (j * (2 d + 1) mod n) / n tile widths in dimension d and owning the rows
 *   [j P, (j + 1) P) with P = (t0 + 1)(t1 + 1); a state's action values are
 *   the sum of its rows (added in tiling order) and an update moves each of
 *   them by (new value - old value) / tilings, as qjax's linear_set.
 *
 * gymnax's step: v += (action - 1) * 0.001 - cos(3 p) * 0.0025, v clipped to
 * +-0.07, p += v clipped to [-1.2, 0.6], v = 0 at the left wall when moving
 * left; reward -1; the episode terminates at p >= 0.5 with v >= 0. A reset
 * draws p uniformly in [-0.6, -0.4) with v = 0.
 *
 * Build and run:
 *
 *     cc -O2 -march=native -pthread c_loop_mountaincar.c -lm -o c_loop_mountaincar
 *     ./c_loop_mountaincar NUM_SEEDS NUM_THREADS --mode grid --low L0,L1
 *         --high H0,H1 --buckets N0,N1 --edges0 E,E,... --edges1 E,E,...
 *         [learner options]
 *     ./c_loop_mountaincar NUM_SEEDS NUM_THREADS --mode tiles --low L0,L1
 *         --high H0,H1 --buckets T0,T1 --tilings K [learner options]
 *
 * It prints one JSON line (see c_learner.h): transitions, the training's wall
 * time (thread start to join) and the mean return of the last 100 episodes.
 */

#define NUM_ACTIONS_MAX 3

#include "c_learner.h"

#define NUM_ACTIONS 3
#define DIMS 2
#define MAX_TILINGS 256

/* --- gymnax's MountainCar ----------------------------------------------------- */

#define MIN_POSITION -1.2f
#define MAX_POSITION 0.6f
#define MAX_SPEED 0.07f
#define GOAL_POSITION 0.5f
#define FORCE 0.001f
#define GRAVITY 0.0025f

/* --- the features ------------------------------------------------------------- */

static int TILED = -1; /* -1 until --mode is read */
static int BUCKETS[DIMS], TILINGS = 1, NUM_ROWS, ROWS_PER_TILING;
static float LOW[DIMS], HIGH[DIMS];
static float *EDGES[DIMS];
static int NUM_EDGES[DIMS];
static float DISPLACEMENT[MAX_TILINGS][DIMS];

/* Parses "a,b,c" into a new array of floats; returns the count. */
static int parse_floats(const char *text, float **out) {
    int count = 1;
    for (const char *c = text; *c; c++) count += *c == ',';
    *out = malloc(sizeof **out * (size_t)count);
    char *end;
    for (int i = 0; i < count; i++) {
        (*out)[i] = strtof(text, &end);
        text = *end == ',' ? end + 1 : end;
    }
    return count;
}

static int parse_pair(const char *text, float pair[DIMS]) {
    float *values;
    int count = parse_floats(text, &values);
    if (count == DIMS) pair[0] = values[0], pair[1] = values[1];
    free(values);
    return count == DIMS;
}

static int task_option(const char *name, const char *value) {
    if (!strcmp(name, "--mode")) {
        TILED = !strcmp(value, "tiles") ? 1 : (!strcmp(value, "grid") ? 0 : -1);
        return TILED >= 0;
    }
    if (!strcmp(name, "--low")) return parse_pair(value, LOW);
    if (!strcmp(name, "--high")) return parse_pair(value, HIGH);
    if (!strcmp(name, "--buckets")) {
        float pair[DIMS];
        if (!parse_pair(value, pair)) return 0;
        BUCKETS[0] = (int)pair[0], BUCKETS[1] = (int)pair[1];
        return BUCKETS[0] >= 1 && BUCKETS[1] >= 1;
    }
    if (!strcmp(name, "--tilings")) {
        TILINGS = atoi(value);
        return TILINGS >= 1 && TILINGS <= MAX_TILINGS;
    }
    for (int d = 0; d < DIMS; d++) {
        char option[16];
        snprintf(option, sizeof option, "--edges%d", d);
        if (!strcmp(name, option)) {
            NUM_EDGES[d] = parse_floats(value, &EDGES[d]);
            return 1;
        }
    }
    return 0;
}

static int task_ready(void) {
    if (TILED < 0 || BUCKETS[0] < 1 || BUCKETS[1] < 1) {
        fprintf(stderr, "c_loop_mountaincar: --mode and --buckets are needed\n");
        return 0;
    }
    if (TILED) {
        ROWS_PER_TILING = (BUCKETS[0] + 1) * (BUCKETS[1] + 1);
        NUM_ROWS = TILINGS * ROWS_PER_TILING;
        /* qjax.features.tile_displacements, computed in double, used in float. */
        for (int j = 0; j < TILINGS; j++)
            for (int d = 0; d < DIMS; d++)
                DISPLACEMENT[j][d] = (float)((double)((j * (2 * d + 1)) % TILINGS) / TILINGS);
        return 1;
    }
    for (int d = 0; d < DIMS; d++) {
        if (BUCKETS[d] > 1 && NUM_EDGES[d] != BUCKETS[d] - 1) {
            fprintf(stderr, "c_loop_mountaincar: --edges%d needs %d values\n", d,
                    BUCKETS[d] - 1);
            return 0;
        }
    }
    TILINGS = 1;
    NUM_ROWS = BUCKETS[0] * BUCKETS[1];
    return 1;
}

/* qjax's bucket of one value within the bounds: the number of edges at or
 * below it, found by bisection (the edges do not decrease). */
static inline int bucket(float x, int d) {
    if (BUCKETS[d] == 1 || x <= LOW[d]) return 0;
    if (x >= HIGH[d]) return BUCKETS[d] - 1;
    int low = 0, high = NUM_EDGES[d]; /* the count is in [low, high] */
    while (low < high) {
        int mid = (low + high) / 2;
        if (x >= EDGES[d][mid])
            low = mid + 1;
        else
            high = mid;
    }
    return low;
}

/* The state's rows: one (grid) or one per tiling (tiles). */
static inline void rows_of(float p, float v, int rows[]) {
    if (!TILED) {
        rows[0] = bucket(p, 0) * BUCKETS[1] + bucket(v, 1);
        return;
    }
    float obs[DIMS] = {p, v}, position[DIMS];
    for (int d = 0; d < DIMS; d++) {
        float unit = (obs[d] - LOW[d]) / (HIGH[d] - LOW[d]);
        unit = unit < 0.0f ? 0.0f : (unit > 1.0f ? 1.0f : unit);
        position[d] = unit * (float)BUCKETS[d];
    }
    for (int j = 0; j < TILINGS; j++) {
        int index[DIMS];
        for (int d = 0; d < DIMS; d++) {
            int i = (int)floorf(position[d] + DISPLACEMENT[j][d]);
            index[d] = i < 0 ? 0 : (i > BUCKETS[d] ? BUCKETS[d] : i);
        }
        rows[j] = j * ROWS_PER_TILING + index[0] * (BUCKETS[1] + 1) + index[1];
    }
}

/* The state's action values: the sum of its rows, in tiling order. */
static inline void values_of(const float *w, const int rows[], float out[NUM_ACTIONS]) {
    for (int a = 0; a < NUM_ACTIONS; a++) out[a] = w[rows[0] * NUM_ACTIONS + a];
    for (int j = 1; j < TILINGS; j++)
        for (int a = 0; a < NUM_ACTIONS; a++) out[a] += w[rows[j] * NUM_ACTIONS + a];
}

/* --- one seed ------------------------------------------------------------- */

static void train_seed(uint64_t seed, totals_t *out) {
    rng_t rng = {seed};
    float *w = calloc((size_t)NUM_ROWS * NUM_ACTIONS, sizeof *w);
    if (!w) {
        fprintf(stderr, "out of memory\n");
        exit(1);
    }
    int rows[MAX_TILINGS], next_rows[MAX_TILINGS];
    float values[NUM_ACTIONS], next_values[NUM_ACTIONS];

    for (int episode = 0; episode < LEARNER.max_episodes; episode++) {
        double explore = rate(episode, LEARNER.min_explore, LEARNER.max_explore);
        float lr = (float)rate(episode, LEARNER.min_learning, LEARNER.max_learning);
        float p = -0.6f + 0.2f * rng_uniform24(&rng), v = 0.0f;
        rows_of(p, v, rows);
        values_of(w, rows, values);
        int action = epsilon_greedy(values, NULL, NUM_ACTIONS, explore, &rng);
        double episode_return = 0.0;

        for (int t = 0; LEARNER.horizon == 0 || t < LEARNER.horizon; t++) {
            v = v + (float)(action - 1) * FORCE - cosf(3.0f * p) * GRAVITY;
            v = v < -MAX_SPEED ? -MAX_SPEED : (v > MAX_SPEED ? MAX_SPEED : v);
            p = p + v;
            p = p < MIN_POSITION ? MIN_POSITION : (p > MAX_POSITION ? MAX_POSITION : p);
            if (p == MIN_POSITION && v < 0.0f) v = 0.0f;
            const float reward = -1.0f;
            int terminated = p >= GOAL_POSITION && v >= 0.0f;
            int truncated = LEARNER.horizon && t + 1 >= LEARNER.horizon;
            episode_return += reward;
            out->steps++;

            rows_of(p, v, next_rows);
            values_of(w, next_rows, next_values);
            int next_action = 0;
            float value;
            if (LEARNER.sarsa) { /* chosen before the update, as qjax does */
                next_action = epsilon_greedy(next_values, NULL, NUM_ACTIONS, explore, &rng);
                value = next_values[next_action];
            } else {
                value = row_max(next_values, NULL, NUM_ACTIONS);
            }
            float discount = LEARNER.textbook && terminated ? 0.0f : LEARNER.discount;
            float old = values[action];
            float updated = old + lr * (reward + discount * value - old);
            /* Each active weight moves by an equal share of the change. */
            float share = (updated - old) / (float)TILINGS;
            for (int j = 0; j < TILINGS; j++) w[rows[j] * NUM_ACTIONS + action] += share;

            if (terminated || truncated) break;
            for (int j = 0; j < TILINGS; j++) rows[j] = next_rows[j];
            /* After the update: the values the next step moves from. */
            values_of(w, rows, values);
            action = LEARNER.sarsa
                         ? next_action
                         : epsilon_greedy(values, NULL, NUM_ACTIONS, explore, &rng);
        }
        out->episodes++;
        if (scored(episode)) {
            out->last_return += episode_return;
            out->last_count++;
        }
    }
    free(w);
}

int main(int argc, char **argv) {
    return learner_main(argc, argv, "c_loop_mountaincar");
}
