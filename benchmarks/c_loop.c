/*
 * A plain C baseline for qjax's benchmark: the article's tabular Q-learner on
 * CartPole-v0 ("Balancing CartPole with Machine Learning", Sean Saito), as a
 * straightforward loop with no vectorisation tricks, so that qjax's
 * transitions per second can be read against what ordinary compiled code
 * reaches on the same machine.
 *
 * The algorithm follows tests/article_reference.py (the NumPy transcription
 * the tests use): Gymnasium's CartPole physics in double precision, float32
 * observations bucketised with the article's bounds, epsilon-greedy actions
 * from a float Q table, per-episode explore and learning rates, and a stop
 * once more than STREAK_TO_END consecutive episodes last 200 steps. Random
 * numbers come from a per-seed splitmix64 stream rather than Gymnasium's
 * generators, so individual seeds do not reproduce the reference's episodes;
 * the statistics over many seeds should agree.
 *
 * Build and run:
 *
 *     cc -O2 -march=native -pthread c_loop.c -lm -o c_loop
 *     ./c_loop NUM_SEEDS NUM_THREADS
 *
 * It prints one JSON line with the total number of transitions learned from,
 * the wall time of the training alone (thread start to thread join), the
 * fraction of seeds that met the stopping rule within MAX_EPISODES and the
 * mean return (length) of each seed's last LAST_EPISODES episodes, the score
 * bench.py reads next to qjax's.
 */

#define _POSIX_C_SOURCE 199309L /* clock_gettime under -std=c99 */

#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

/* --- CartPole-v0, as Gymnasium defines it -------------------------------- */

#define GRAVITY 9.8
#define MASSCART 1.0
#define MASSPOLE 0.1
#define TOTAL_MASS (MASSPOLE + MASSCART)
#define LENGTH 0.5 /* half the pole's length */
#define POLEMASS_LENGTH (MASSPOLE * LENGTH)
#define FORCE_MAG 10.0
#define TAU 0.02
#define X_THRESHOLD 2.4
/* 12 degrees in radians, spelled out: M_PI is not part of C99. */
#define THETA_THRESHOLD 0.20943951023931953
/* CartPole-v0 is registered with a 200-step TimeLimit: the episode is
 * truncated after its 200th step, before the learner's 250-step cap. */
#define TIME_LIMIT 200

/* --- the article's learner ------------------------------------------------ */

#define NUM_ACTIONS 2
#define MAX_EPISODES 1000
#define MAX_TIME_STEPS 250
#define STREAK_TO_END 120
#define SOLVED_TIME 199
#define DISCOUNT 0.99f
#define MIN_EXPLORE 0.01
#define MAX_EXPLORE 1.0
#define MIN_LEARNING 0.1
#define MAX_LEARNING 0.5
#define DECAY_CONSTANT 25.0
#define LAST_EPISODES 100 /* the mean return reported is over these */

/* Buckets (1, 1, 6, 3): only the pole angle and its angular velocity are
 * looked at; the cart's position and velocity each fall in a single bucket,
 * so they never change the state index and are not bucketised at all. */
#define THETA_BUCKETS 6
#define THETA_DOT_BUCKETS 3
#define NUM_STATES (THETA_BUCKETS * THETA_DOT_BUCKETS)

/* The article's bounds. The angle's come from the observation space, whose
 * float32 limit is twice the termination angle (24 degrees) rounded to
 * float32; the angular velocity's are +-radians(50). */
#define THETA_HIGH 0.41887903213500977
#define THETA_DOT_HIGH 0.8726646259971648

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

/* --- the discretisation --------------------------------------------------- */

/* One dimension of the article's bucketize_state_value, computed the way the
 * reference computes it on float32 observations: the comparisons and the
 * final scaling * value - offset happen in float32, the width, offset and
 * scaling themselves in double, and the result is rounded half to even
 * (rintf under the default rounding mode). The float32 product is formed as
 * an exact double product rounded once to float, which gives the correctly
 * rounded float32 product and keeps the compiler from fusing the multiply and
 * the subtraction into one FMA (which would round differently). */
static inline int bucket(float value, double low, double high, int buckets) {
    if (value <= (float)low) return 0;
    if (value >= (float)high) return buckets - 1;
    double width = high - low;
    float offset = (float)((buckets - 1) * low / width);
    float scaling = (float)((buckets - 1) / width);
    float product = (float)((double)scaling * (double)value);
    return (int)rintf(product - offset);
}

static inline int state_index(const double s[4]) {
    int i = bucket((float)s[2], -THETA_HIGH, THETA_HIGH, THETA_BUCKETS);
    int j = bucket((float)s[3], -THETA_DOT_HIGH, THETA_DOT_HIGH, THETA_DOT_BUCKETS);
    return i * THETA_DOT_BUCKETS + j;
}

/* --- one seed ------------------------------------------------------------- */

/* The article's per-episode schedule, clipped to [low, high]. */
static double rate(int episode, double low, double high) {
    double value = 1.0 - log10((episode + 1) / DECAY_CONSTANT);
    return value < low ? low : (value > high ? high : value);
}

/* Trains one agent; returns the number of transitions, sets *solved when
 * the streak rule ended training before MAX_EPISODES ran out and *last to
 * the mean return of the last LAST_EPISODES episodes (of all, if fewer). */
static uint64_t train_seed(uint64_t seed, int *solved, double *last) {
    /* splitmix64 adds its constant before mixing, so the raw seed works as
     * the state, zero included. */
    rng_t rng = {seed};

    float q[NUM_STATES][NUM_ACTIONS] = {{0.0f}};
    uint64_t steps = 0;
    int streak = 0;
    *solved = 0;
    /* The last episodes' returns, a ring: the run may stop at any episode. */
    int returns[LAST_EPISODES], episodes = 0;

    for (int episode = 0; episode < MAX_EPISODES; episode++) {
        double explore = rate(episode, MIN_EXPLORE, MAX_EXPLORE);
        /* The Q table is float32, like qjax's, so the learning rate is too. */
        float lr = (float)rate(episode, MIN_LEARNING, MAX_LEARNING);

        /* Gymnasium's reset: each state variable uniform in [-0.05, 0.05). */
        double s[4];
        for (int k = 0; k < 4; k++) s[k] = rng_uniform(&rng) * 0.1 - 0.05;
        int prev = state_index(s);

        for (int t = 0; t < MAX_TIME_STEPS; t++) {
            int action;
            if (rng_uniform(&rng) < explore) {
                action = (int)(rng_next(&rng) >> 63); /* a fair coin */
            } else {
                /* np.argmax: on a tie the first (lowest) action wins. */
                action = q[prev][1] > q[prev][0] ? 1 : 0;
            }

            /* Gymnasium's CartPole step with Euler integration. */
            double x = s[0], x_dot = s[1], theta = s[2], theta_dot = s[3];
            double force = action == 1 ? FORCE_MAG : -FORCE_MAG;
            double costheta = cos(theta), sintheta = sin(theta);
            double temp =
                (force + POLEMASS_LENGTH * theta_dot * theta_dot * sintheta) / TOTAL_MASS;
            double thetaacc =
                (GRAVITY * sintheta - costheta * temp) /
                (LENGTH * (4.0 / 3.0 - MASSPOLE * costheta * costheta / TOTAL_MASS));
            double xacc = temp - POLEMASS_LENGTH * thetaacc * costheta / TOTAL_MASS;
            s[0] = x + TAU * x_dot;
            s[1] = x_dot + TAU * xacc;
            s[2] = theta + TAU * theta_dot;
            s[3] = theta_dot + TAU * thetaacc;
            steps++;

            int terminated = s[0] < -X_THRESHOLD || s[0] > X_THRESHOLD ||
                             s[2] < -THETA_THRESHOLD || s[2] > THETA_THRESHOLD;
            int truncated = t + 1 >= TIME_LIMIT;
            int next = state_index(s);

            /* Q-learning with a reward of 1 per step. Like the article, this
             * bootstraps from the next state even when the episode has just
             * ended there. */
            float best = q[next][1] > q[next][0] ? q[next][1] : q[next][0];
            q[prev][action] += lr * (1.0f + DISCOUNT * best - q[prev][action]);

            if (terminated || truncated || t + 1 >= MAX_TIME_STEPS) {
                /* A reward of 1 per step: the return is the length. */
                returns[episodes++ % LAST_EPISODES] = t + 1;
            }
            if (terminated || truncated) {
                streak = t >= SOLVED_TIME ? streak + 1 : 0;
                break;
            }
            prev = next;
        }

        if (streak > STREAK_TO_END) {
            *solved = 1;
            break;
        }
    }
    int kept = episodes < LAST_EPISODES ? episodes : LAST_EPISODES;
    long total = 0;
    for (int k = 0; k < kept; k++) total += returns[k];
    *last = kept ? (double)total / kept : 0.0;
    return steps;
}

/* --- threads -------------------------------------------------------------- */

typedef struct {
    int first, stride, num_seeds; /* this thread trains first, first+stride, ... */
    uint64_t steps;
    int solved;
    double last; /* the sum over its seeds of their last episodes' mean return */
} job_t;

/* Seeds are dealt round-robin so that every thread gets a similar mix of
 * quick (solved early) and slow (never solved) seeds; results stay in the
 * thread's own job until it finishes, so threads share nothing while they
 * run. */
static void *run_job(void *arg) {
    job_t *job = arg;
    uint64_t steps = 0;
    int solved = 0;
    double last = 0.0;
    for (int seed = job->first; seed < job->num_seeds; seed += job->stride) {
        int ok;
        double mean;
        steps += train_seed((uint64_t)seed, &ok, &mean);
        solved += ok;
        last += mean;
    }
    job->steps = steps;
    job->solved = solved;
    job->last = last;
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
        jobs[k] = (job_t){k, threads, num_seeds, 0, 0, 0.0};
        if (pthread_create(&ids[k], NULL, run_job, &jobs[k]) != 0) {
            fprintf(stderr, "pthread_create failed\n");
            return 1;
        }
    }
    uint64_t steps = 0;
    int solved = 0;
    double last = 0.0;
    for (int k = 0; k < threads; k++) {
        pthread_join(ids[k], NULL);
        steps += jobs[k].steps;
        solved += jobs[k].solved;
        last += jobs[k].last;
    }
    double seconds = now_seconds() - start;

    printf("{\"num_seeds\": %d, \"threads\": %d, \"transitions\": %llu,"
           " \"seconds\": %.6f, \"transitions_per_s\": %.1f,"
           " \"solved_fraction\": %.6f, \"last_return\": %.6f}\n",
           num_seeds, threads, (unsigned long long)steps, seconds,
           (double)steps / seconds, (double)solved / num_seeds, last / num_seeds);
    free(ids);
    free(jobs);
    return 0;
}
