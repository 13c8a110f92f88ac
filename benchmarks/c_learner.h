/*
 * What the plain C loops of benchmarks/ share (c_loop_finite.c,
 * c_loop_blackjack.c, c_loop_mountaincar.c): a qjax learner's settings read
 * from the command line, its random numbers, its per-episode rates, its
 * epsilon-greedy choice over one row of action values, and a harness that
 * trains seeds round-robin on POSIX threads and prints one JSON line.
 *
 * bench.py reads the settings from qjax.Config(env_id=...) and passes them
 * as options, so that no task's learner is written down twice:
 *
 *     ./c_loop_X NUM_SEEDS NUM_THREADS [--name value]...
 *
 * The learner's options (every loop):
 *   --algorithm q_learning|sarsa   --max-episodes N    --horizon N (0: none)
 *   --discount F   --min-explore F  --max-explore F    --min-learning F
 *   --max-learning F  --decay F     --tie-break first|random
 *   --bootstrap textbook|article
 * Any other option goes to the loop's own task_option().
 *
 * A loop defines, before including this file, NUM_ACTIONS_MAX (its largest
 * action count) and, after it, the functions declared at the end.
 */

#ifndef C_LEARNER_H
#define C_LEARNER_H

#define _POSIX_C_SOURCE 199309L /* clock_gettime under -std=c99 */

#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* The episodes at the end of a run whose mean return is the learned score
 * (fewer when a run has fewer episodes), as bench.py reads qjax's. */
#define LAST_EPISODES 100

/* --- the learner's settings ------------------------------------------------ */

typedef struct {
    int sarsa;        /* 0: Q-learning, 1: Sarsa */
    int max_episodes; /* episodes per seed */
    int horizon;      /* steps after which an episode ends (0: never) */
    float discount;
    double min_explore, max_explore, min_learning, max_learning, decay;
    int tie_random; /* greedy ties: 0 the lowest action, 1 uniformly at random */
    int textbook;   /* 1: no bootstrap from a terminal state (0: the article's) */
} learner_t;

static learner_t LEARNER = {0, 1000, 0, 0.99f, 0.01, 1.0, 0.1, 0.5, 25.0, 0, 1};

/* The loop's own options, and its setup once they are all read. */
static int task_option(const char *name, const char *value);
static int task_ready(void);

static int learner_option(const char *name, const char *value) {
    if (!strcmp(name, "--algorithm")) {
        if (strcmp(value, "q_learning") && strcmp(value, "sarsa")) return 0;
        LEARNER.sarsa = !strcmp(value, "sarsa");
    } else if (!strcmp(name, "--max-episodes")) {
        LEARNER.max_episodes = atoi(value);
    } else if (!strcmp(name, "--horizon")) {
        LEARNER.horizon = atoi(value);
    } else if (!strcmp(name, "--discount")) {
        LEARNER.discount = strtof(value, NULL);
    } else if (!strcmp(name, "--min-explore")) {
        LEARNER.min_explore = atof(value);
    } else if (!strcmp(name, "--max-explore")) {
        LEARNER.max_explore = atof(value);
    } else if (!strcmp(name, "--min-learning")) {
        LEARNER.min_learning = atof(value);
    } else if (!strcmp(name, "--max-learning")) {
        LEARNER.max_learning = atof(value);
    } else if (!strcmp(name, "--decay")) {
        LEARNER.decay = atof(value);
    } else if (!strcmp(name, "--tie-break")) {
        LEARNER.tie_random = !strcmp(value, "random");
    } else if (!strcmp(name, "--bootstrap")) {
        LEARNER.textbook = !strcmp(value, "textbook");
    } else {
        return task_option(name, value);
    }
    return 1;
}

/* --- random numbers ------------------------------------------------------- */

/* splitmix64: one 64-bit word of state, a handful of instructions per draw,
 * and well-spread streams from consecutive seeds. Each seed owns its state,
 * so results do not depend on how seeds are spread over threads. */
typedef struct {
    uint64_t state;
} rng_t;

static inline uint64_t rng_next(rng_t *rng) {
    uint64_t z = (rng->state += UINT64_C(0x9E3779B97F4A7C15));
    z = (z ^ (z >> 30)) * UINT64_C(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94D049BB133111EB);
    return z ^ (z >> 31);
}

/* A double in [0, 1) from the top 53 bits. */
static inline double rng_uniform(rng_t *rng) {
    return (double)(rng_next(rng) >> 11) * 0x1.0p-53;
}

/* A float in [0, 1) on qjax's 2**-24 grid, to compare with float32
 * cumulative probabilities as qjax's finite tasks do. */
static inline float rng_uniform24(rng_t *rng) {
    return (float)(rng_next(rng) >> 40) * 0x1.0p-24f;
}

/* An integer in [0, n), n >= 1 (the modulo bias is below n / 2**64). */
static inline int rng_below(rng_t *rng, int n) {
    return (int)(rng_next(rng) % (uint64_t)n);
}

/* --- the schedules and the policy ----------------------------------------- */

/* The article's per-episode schedule 1 - log10((episode + 1) / decay),
 * clipped to [low, high]. */
static double rate(int episode, double low, double high) {
    double value = 1.0 - log10((episode + 1) / LEARNER.decay);
    return value < low ? low : (value > high ? high : value);
}

/* max over the legal actions of a row (legal NULL: all); 0 where none is
 * legal (a terminal row), as qjax's max_value. */
static inline float row_max(const float *row, const unsigned char *legal, int n) {
    float best = 0.0f;
    int any = 0;
    for (int a = 0; a < n; a++) {
        if (legal && !legal[a]) continue;
        if (!any || row[a] > best) best = row[a];
        any = 1;
    }
    return best;
}

/* The greedy action over the legal actions: the lowest maximizer, or one
 * drawn uniformly among them (LEARNER.tie_random). */
static inline int greedy(const float *row, const unsigned char *legal, int n, rng_t *rng) {
    float best = row_max(row, legal, n);
    int ties[NUM_ACTIONS_MAX], count = 0;
    for (int a = 0; a < n; a++)
        if ((!legal || legal[a]) && row[a] == best) ties[count++] = a;
    if (count == 0) return 0; /* a terminal row: never acted in */
    if (count == 1 || !LEARNER.tie_random) return ties[0];
    return ties[rng_below(rng, count)];
}

/* Epsilon-greedy: with probability explore a legal action uniformly at
 * random (Gymnasium's action_space.sample(), or its masked form), else the
 * greedy one. */
static inline int epsilon_greedy(const float *row, const unsigned char *legal, int n,
                                 double explore, rng_t *rng) {
    if (rng_uniform(rng) < explore) {
        if (!legal) return rng_below(rng, n);
        int options[NUM_ACTIONS_MAX], count = 0;
        for (int a = 0; a < n; a++)
            if (legal[a]) options[count++] = a;
        return count ? options[rng_below(rng, count)] : 0;
    }
    return greedy(row, legal, n, rng);
}

/* --- one seed's totals and the threads ------------------------------------- */

typedef struct {
    uint64_t steps, episodes;
    double last_return; /* the sum of the last episodes' returns */
    int last_count;     /* how many episodes that is */
} totals_t;

/* Trains one agent from its seed, adding to *out (each loop defines it). */
static void train_seed(uint64_t seed, totals_t *out);

/* Whether an episode (0-based) is among the last whose returns are scored. */
static inline int scored(int episode) {
    return episode >= LEARNER.max_episodes - LAST_EPISODES;
}

typedef struct {
    int first, stride, num_seeds; /* this thread trains first, first+stride, ... */
    totals_t totals;
} job_t;

/* Seeds are dealt round-robin; results stay in the thread's own job until it
 * finishes, so threads share nothing while they run. */
static void *run_job(void *arg) {
    job_t *job = arg;
    for (int seed = job->first; seed < job->num_seeds; seed += job->stride)
        train_seed((uint64_t)seed, &job->totals);
    return NULL;
}

static double now_seconds(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Reads the arguments, trains every seed and prints the JSON line. */
static int learner_main(int argc, char **argv, const char *name) {
    if (argc < 3 || argc % 2 == 0) {
        fprintf(stderr, "usage: %s NUM_SEEDS NUM_THREADS [--name value]...\n", argv[0]);
        return 2;
    }
    int num_seeds = atoi(argv[1]);
    int threads = atoi(argv[2]);
    for (int i = 3; i < argc; i += 2) {
        if (!learner_option(argv[i], argv[i + 1])) {
            fprintf(stderr, "%s: bad option %s %s\n", name, argv[i], argv[i + 1]);
            return 2;
        }
    }
    if (num_seeds < 1 || threads < 1 || LEARNER.max_episodes < 1) {
        fprintf(stderr, "NUM_SEEDS, NUM_THREADS and --max-episodes must be positive\n");
        return 2;
    }
    if (!task_ready()) return 2;
    if (threads > num_seeds) threads = num_seeds; /* no idle threads */

    pthread_t *ids = malloc(sizeof *ids * (size_t)threads);
    job_t *jobs = calloc((size_t)threads, sizeof *jobs);
    if (!ids || !jobs) {
        fprintf(stderr, "out of memory\n");
        return 1;
    }
    double start = now_seconds();
    for (int k = 0; k < threads; k++) {
        jobs[k].first = k;
        jobs[k].stride = threads;
        jobs[k].num_seeds = num_seeds;
        if (pthread_create(&ids[k], NULL, run_job, &jobs[k]) != 0) {
            fprintf(stderr, "pthread_create failed\n");
            return 1;
        }
    }
    totals_t all = {0, 0, 0.0, 0};
    for (int k = 0; k < threads; k++) {
        pthread_join(ids[k], NULL);
        all.steps += jobs[k].totals.steps;
        all.episodes += jobs[k].totals.episodes;
        all.last_return += jobs[k].totals.last_return;
        all.last_count += jobs[k].totals.last_count;
    }
    double seconds = now_seconds() - start;

    printf("{\"loop\": \"%s\", \"num_seeds\": %d, \"threads\": %d,"
           " \"transitions\": %llu, \"episodes\": %llu, \"seconds\": %.6f,"
           " \"transitions_per_s\": %.1f, \"last_episodes\": %d,"
           " \"last_return\": %.6f}\n",
           name, num_seeds, threads, (unsigned long long)all.steps,
           (unsigned long long)all.episodes, seconds, (double)all.steps / seconds,
           all.last_count / num_seeds, all.last_return / (all.last_count ? all.last_count : 1));
    free(ids);
    free(jobs);
    return 0;
}

#endif /* C_LEARNER_H */
