/*
 * A plain C baseline for qjax's benchmark on a second task: tabular
 * Q-learning on Gymnasium's slippery 4x4 FrozenLake-v1 with qjax's defaults
 * for it (qjax.Config(env_id="FrozenLake-v1"), qjax/_defaults.py): 1,000
 * episodes of at most 100 steps, discount 0.99, exploration 1 -> 0.01 and
 * learning 0.5 -> 0.05 by the article's log decay with constant 100, the
 * textbook bootstrap (none from a hole or the goal), greedy ties broken
 * uniformly at random, and no early stop. Written like c_loop.c (the
 * CartPole learner): a straightforward loop, one Q table per seed, seeds
 * dealt round-robin over POSIX threads.
 *
 * The lake is gymnax's FrozenLake, the one qjax steps: actions 0 left,
 * 1 down, 2 right, 3 up; the chosen move happens with probability 1/3,
 * otherwise one of the two perpendicular moves (each 1/3); a move off the
 * lake stays put; reward 1 at the goal; a hole or the goal ends the episode.
 * Random numbers come from a per-seed splitmix64 stream.
 *
 * Build and run:
 *
 *     cc -O2 -march=native -pthread c_loop_frozenlake.c -lm -o c_loop_frozenlake
 *     ./c_loop_frozenlake NUM_SEEDS NUM_THREADS
 *
 * It prints one JSON line with the total number of transitions learned from,
 * the wall time of the training alone (thread start to thread join) and the
 * mean success rate of the seeds' last 100 episodes.
 */

#define _POSIX_C_SOURCE 199309L /* clock_gettime under -std=c99 */

#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

/* --- FrozenLake-v1, the 4x4 map ------------------------------------------- */

#define SIZE 4
#define NUM_STATES (SIZE * SIZE)
#define NUM_ACTIONS 4
#define TIME_LIMIT 100 /* Gymnasium's registration */
#define SUCCESS_RATE (1.0 / 3.0)

/* S F F F / F H F H / F F F H / H F F G: 1 marks a hole or the goal. */
static const int ENDS[NUM_STATES] = {0, 0, 0, 0, 0, 1, 0, 1, 0, 0, 0, 1, 1, 0, 0, 1};
#define GOAL (NUM_STATES - 1)
static const int MOVE_ROW[NUM_ACTIONS] = {0, 1, 0, -1};
static const int MOVE_COL[NUM_ACTIONS] = {-1, 0, 1, 0};

/* --- qjax's FrozenLake-v1 learner ------------------------------------------ */

#define MAX_EPISODES 1000
#define MAX_TIME_STEPS 100
#define DISCOUNT 0.99f
#define MIN_EXPLORE 0.01
#define MAX_EXPLORE 1.0
#define MIN_LEARNING 0.05
#define MAX_LEARNING 0.5
#define DECAY_CONSTANT 100.0
#define LAST_EPISODES 100 /* the success rate reported is over these */

/* --- random numbers ------------------------------------------------------- */

/* splitmix64: one 64-bit word of state, a handful of instructions per draw,
 * and well-spread streams from consecutive seeds, which is all a baseline
 * needs. Each seed owns its own state, so results do not depend on how seeds
 * are spread over threads. */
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

/* --- one seed ------------------------------------------------------------- */

/* The article's per-episode schedule, clipped to [low, high]. */
static double rate(int episode, double low, double high) {
    double value = 1.0 - log10((episode + 1) / DECAY_CONSTANT);
    return value < low ? low : (value > high ? high : value);
}

/* The greedy action of a row, ties broken uniformly at random. */
static inline int greedy(const float row[NUM_ACTIONS], rng_t *rng) {
    float best = row[0];
    for (int a = 1; a < NUM_ACTIONS; a++) best = row[a] > best ? row[a] : best;
    int ties[NUM_ACTIONS], count = 0;
    for (int a = 0; a < NUM_ACTIONS; a++)
        if (row[a] == best) ties[count++] = a;
    return count == 1 ? ties[0] : ties[rng_next(rng) % (uint64_t)count];
}

/* Trains one agent; returns the number of transitions and adds the goals
 * reached in the last LAST_EPISODES episodes to *goals. */
static uint64_t train_seed(uint64_t seed, int *goals) {
    rng_t rng = {seed};
    float q[NUM_STATES][NUM_ACTIONS] = {{0.0f}};
    uint64_t steps = 0;
    *goals = 0;

    for (int episode = 0; episode < MAX_EPISODES; episode++) {
        double explore = rate(episode, MIN_EXPLORE, MAX_EXPLORE);
        float lr = (float)rate(episode, MIN_LEARNING, MAX_LEARNING);
        int s = 0; /* the start tile */

        for (int t = 0; t < MAX_TIME_STEPS && t < TIME_LIMIT; t++) {
            int action = rng_uniform(&rng) < explore ? (int)(rng_next(&rng) >> 62)
                                                     : greedy(q[s], &rng);
            /* gymnax's slip: the chosen move or a perpendicular one. */
            int move = action;
            if (rng_uniform(&rng) >= SUCCESS_RATE)
                move = (action + ((rng_next(&rng) >> 63) ? 1 : 3)) % NUM_ACTIONS;
            int row = s / SIZE + MOVE_ROW[move], col = s % SIZE + MOVE_COL[move];
            row = row < 0 ? 0 : (row >= SIZE ? SIZE - 1 : row);
            col = col < 0 ? 0 : (col >= SIZE ? SIZE - 1 : col);
            int next = row * SIZE + col;
            float reward = next == GOAL ? 1.0f : 0.0f;
            int terminated = ENDS[next];
            steps++;

            /* The textbook target: no bootstrap from a hole or the goal. */
            float best = q[next][0];
            for (int a = 1; a < NUM_ACTIONS; a++)
                best = q[next][a] > best ? q[next][a] : best;
            float target = reward + (terminated ? 0.0f : DISCOUNT * best);
            q[s][action] += lr * (target - q[s][action]);

            if (terminated) {
                if (next == GOAL && episode >= MAX_EPISODES - LAST_EPISODES) ++*goals;
                break;
            }
            s = next;
        }
    }
    return steps;
}

/* --- threads -------------------------------------------------------------- */

typedef struct {
    int first, stride, num_seeds; /* this thread trains first, first+stride, ... */
    uint64_t steps;
    int goals;
} job_t;

/* Seeds are dealt round-robin, as in c_loop.c (here every seed runs all
 * its episodes); results stay in the thread's own job until it finishes, so
 * threads share nothing while they run. */
static void *run_job(void *arg) {
    job_t *job = arg;
    uint64_t steps = 0;
    int goals = 0;
    for (int seed = job->first; seed < job->num_seeds; seed += job->stride) {
        int reached;
        steps += train_seed((uint64_t)seed, &reached);
        goals += reached;
    }
    job->steps = steps;
    job->goals = goals;
    return NULL;
}

static double now_seconds(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(int argc, char **argv) {
    if (argc != 3) {
        fprintf(stderr, "usage: %s NUM_SEEDS NUM_THREADS\n", argv[0]);
        return 2;
    }
    int num_seeds = atoi(argv[1]);
    int threads = atoi(argv[2]);
    if (num_seeds < 1 || threads < 1) {
        fprintf(stderr, "NUM_SEEDS and NUM_THREADS must be positive\n");
        return 2;
    }
    if (threads > num_seeds) threads = num_seeds; /* no idle threads */

    pthread_t *ids = malloc(sizeof *ids * (size_t)threads);
    job_t *jobs = malloc(sizeof *jobs * (size_t)threads);
    if (!ids || !jobs) {
        fprintf(stderr, "out of memory\n");
        return 1;
    }

    double start = now_seconds();
    for (int k = 0; k < threads; k++) {
        jobs[k] = (job_t){k, threads, num_seeds, 0, 0};
        if (pthread_create(&ids[k], NULL, run_job, &jobs[k]) != 0) {
            fprintf(stderr, "pthread_create failed\n");
            return 1;
        }
    }
    uint64_t steps = 0;
    int goals = 0;
    for (int k = 0; k < threads; k++) {
        pthread_join(ids[k], NULL);
        steps += jobs[k].steps;
        goals += jobs[k].goals;
    }
    double seconds = now_seconds() - start;

    printf("{\"num_seeds\": %d, \"threads\": %d, \"transitions\": %llu,"
           " \"seconds\": %.6f, \"transitions_per_s\": %.1f,"
           " \"last_success_rate\": %.6f}\n",
           num_seeds, threads, (unsigned long long)steps, seconds,
           (double)steps / seconds,
           (double)goals / ((double)num_seeds * LAST_EPISODES));
    free(ids);
    free(jobs);
    return 0;
}
