/*
 * A plain C baseline for Blackjack-v1 in qjax's benchmark: the task's
 * default learner (c_learner.h; bench.py passes qjax.Config(env_id=
 * "Blackjack-v1")'s settings) on Gymnasium's Blackjack, simulated here
 * directly rather than read from qjax's model of it, so that the learned
 * score is also a check of that model.
 *
 * The rules are Gymnasium's Blackjack-v1 defaults, Sutton & Barto's
 * (sab=True; Example 5.1): an infinite deck (1..9 and four tens: ace 1, a
 * face card 10), two cards each; the player hits (1) or sticks (0); a hit
 * over 21 busts (-1, the episode ends); a stick lets the dealer draw while
 * the dealer's sum is below 17 (a usable ace counts 11, so a soft 17
 * stands), then pays +1, 0 or -1 by comparing the sums (a bust scores 0); a
 * natural (ace and ten in two cards) wins +1 against a dealer without one.
 * The player may hit on 21. The observation (the player's sum with a usable
 * ace counted 11, the dealer's first card, whether the ace is usable) is the
 * table row qjax uses: ((min(sum, 22) - 4) * 10 + dealer - 1) * 2 + ace.
 *
 * Build and run:
 *
 *     cc -O2 -march=native -pthread c_loop_blackjack.c -lm -o c_loop_blackjack
 *     ./c_loop_blackjack NUM_SEEDS NUM_THREADS [learner options]
 *
 * It prints one JSON line (see c_learner.h): transitions, the training's wall
 * time (thread start to join) and the mean return of the last 100 hands.
 */

#define NUM_ACTIONS_MAX 2

#include "c_learner.h"

#define NUM_ROWS (19 * 10 * 2) /* player sums 4..21 and 22 (bust) */
#define NUM_ACTIONS 2

static int task_option(const char *name, const char *value) {
    (void)name, (void)value;
    return 0;
}

static int task_ready(void) { return 1; }

/* --- the game ------------------------------------------------------------- */

typedef struct {
    int total; /* the cards' sum, aces counted 1 */
    int aces;
    int cards;
} hand_t;

/* A card of the infinite deck: 1..9, and 10 four times in thirteen. */
static inline int card(rng_t *rng) {
    int k = rng_below(rng, 13) + 1;
    return k > 10 ? 10 : k;
}

static inline void add(hand_t *hand, int value) {
    hand->total += value;
    hand->aces += value == 1;
    hand->cards++;
}

static inline int usable_ace(const hand_t *hand) {
    return hand->aces > 0 && hand->total + 10 <= 21;
}

static inline int sum_hand(const hand_t *hand) {
    return hand->total + 10 * usable_ace(hand);
}

static inline int natural(const hand_t *hand) {
    return hand->cards == 2 && usable_ace(hand) && hand->total == 11;
}

static inline int row_of(const hand_t *player, int dealer_card) {
    int sum = sum_hand(player);
    sum = sum < 4 ? 4 : (sum > 22 ? 22 : sum);
    return ((sum - 4) * 10 + dealer_card - 1) * 2 + usable_ace(player);
}

/* --- one seed ------------------------------------------------------------- */

static void train_seed(uint64_t seed, totals_t *out) {
    rng_t rng = {seed};
    float q[NUM_ROWS][NUM_ACTIONS] = {{0.0f}};

    for (int episode = 0; episode < LEARNER.max_episodes; episode++) {
        double explore = rate(episode, LEARNER.min_explore, LEARNER.max_explore);
        float lr = (float)rate(episode, LEARNER.min_learning, LEARNER.max_learning);
        hand_t player = {0, 0, 0}, dealer = {0, 0, 0};
        add(&player, card(&rng));
        add(&player, card(&rng));
        add(&dealer, card(&rng));
        int shown = dealer.total;
        add(&dealer, card(&rng));
        int s = row_of(&player, shown);
        int action = epsilon_greedy(q[s], NULL, NUM_ACTIONS, explore, &rng);
        double episode_return = 0.0;

        for (int t = 0; LEARNER.horizon == 0 || t < LEARNER.horizon; t++) {
            float reward = 0.0f;
            int terminated;
            if (action == 1) { /* hit */
                add(&player, card(&rng));
                terminated = sum_hand(&player) > 21;
                reward = terminated ? -1.0f : 0.0f;
            } else { /* stick: the dealer plays */
                while (sum_hand(&dealer) < 17) add(&dealer, card(&rng));
                int mine = sum_hand(&player), theirs = sum_hand(&dealer);
                mine = mine > 21 ? 0 : mine;
                theirs = theirs > 21 ? 0 : theirs;
                reward = (float)((mine > theirs) - (mine < theirs));
                if (natural(&player) && !natural(&dealer)) reward = 1.0f;
                terminated = 1;
            }
            int truncated = LEARNER.horizon && t + 1 >= LEARNER.horizon;
            int next = row_of(&player, shown);
            episode_return += reward;
            out->steps++;

            int next_action = 0;
            float value;
            if (LEARNER.sarsa) {
                next_action = epsilon_greedy(q[next], NULL, NUM_ACTIONS, explore, &rng);
                value = q[next][next_action];
            } else {
                value = row_max(q[next], NULL, NUM_ACTIONS);
            }
            float discount = LEARNER.textbook && terminated ? 0.0f : LEARNER.discount;
            q[s][action] += lr * (reward + discount * value - q[s][action]);

            if (terminated || truncated) break;
            s = next;
            action = LEARNER.sarsa
                         ? next_action
                         : epsilon_greedy(q[next], NULL, NUM_ACTIONS, explore, &rng);
        }
        out->episodes++;
        if (scored(episode)) {
            out->last_return += episode_return;
            out->last_count++;
        }
    }
}

int main(int argc, char **argv) {
    return learner_main(argc, argv, "c_loop_blackjack");
}
