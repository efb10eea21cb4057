/*
 * racingline's TORCS robot (TORCS 1.3.7): drives the line racingline optimized for the car.
 *
 * The line is a CSV file (x_m,y_m,v_mps, a closed loop in TORCS's world coordinates) named by
 * the environment variable RACINGLINE_LINE; four more columns, where it has them, are its pass
 * lines (racingline.passing: the optimizer's fastest line beside a car on this line, to the
 * left and to the right) as offsets from the line and their speeds. The controller (racingline.sim's tracking driver,
 * carried over to TORCS's car):
 *   - speed: the plan's speed a short preview ahead, with feed-forward of the plan's
 *     acceleration, proportional feedback and an integral (drag and cornering take pedal the
 *     feed-forward does not give), the full pedal below the plan's speed where it is neither
 *     cornering nor braking (FULL_AY); the first lap, from the grid, at LAP1_SCALE of the plan;
 *   - ABS (brake eased when a wheel locks); traction control in slip space: simuv2 shares a
 *     tyre's force between its longitudinal and side slip, so a driven wheel's longitudinal
 *     slip is kept inside the friction circle its side slip leaves (the peak of the car's
 *     own magic formula);
 *   - steering: feed-forward of the line's curvature ahead (the kinematic angle, plus the
 *     tyres' slip angle in proportion to the lateral acceleration it takes at the car's
 *     speed, capped: without it a fast sweeper holds the car 1-2 m wide of its line), feedback on
 *     the lateral error projected ahead along the course error (Kapania & Gerdes' lookahead
 *     scheme), saturating, and yaw-rate feedback against the path's (it catches oversteer
 *     before the error grows), the front tyres' slip angle kept near their peak's (past it
 *     more steering loses side force); running wide of the line in a curve lifts the throttle;
 *   - gears: up near the rev limit, down when the lower gear is below it with a margin; the
 *     clutch slips only at the start.
 * RACINGLINE_LOG names a CSV the robot writes its telemetry to (every 0.1 s and at every lap);
 * RACINGLINE_SPEED_SCALE scales the plan's speeds; RACINGLINE_GAINS=NAME=VALUE,... sets the
 * controller's gains (tuning runs); RACINGLINE_SETUP names a car setup (params XML) TORCS
 * merges over the car; past RACINGLINE_MAX_TIME_S of race time the robot ends the process
 * with status 7 (a car stuck off the track: TORCS would run until the laps are done).
 * The module offers ten drivers (indices 1-10), each with its own line, state and log (struct
 * Bot): driver i > 1 reads each of these variables with the suffix _i (RACINGLINE_LINE_2).
 *
 * With RACINGLINE_EXPORT set, rbNewTrack instead writes the track (centre line every metre with
 * the main surface's width to the right and left, the surface friction and the heights at the
 * centre and at the right and left edges) to that
 * file and ends the process: racingline reads TORCS's own track geometry that way.
 */

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <unistd.h>
#include <vector>

#include <tgf.h>
#include <track.h>
#include <car.h>
#include <raceman.h>
#include <robottools.h>
#include <robot.h>

namespace {

struct Line {
    std::vector<double> x, y, v, s, kappa, heading, accel;
    std::vector<double> pl, vl, pr, vr;  // the pass lines: offsets (left +) and speeds
    double length = 0.0;
};

const int EXIT_TIMED_OUT = 7;
const int MAX_CARS = 64;
const int MAX_BOTS = 10;  // racingline's drivers in one race (the module's indices 1-10)
void close_all_logs();

// one racingline car: its line, controller state and log. Index 1 reads the environment's
// RACINGLINE_* variables, index i > 1 the same names with the suffix _i (RACINGLINE_LINE_2)
struct Bot {
    explicit Bot(int index) : suffix(index > 1 ? "_" + std::to_string(index) : "") {}
    std::string suffix;
    const char *env(const char *name) const { return getenv((name + suffix).c_str()); }

    Line line;
    int near_idx = 0;
    bool have_line = false;
    double wheelbase = 2.6;
    double front_arm = 1.3;  // m: the centre of gravity to the front axle
    double ride0 = -1.0;  // the centre of gravity's height over the ground at rest
    double air = 0.0;
    double landed_at = -1e9;
    const double LANDING_S = 0.8;     // s after a landing with softer steering feedback
    const double LANDING_GAIN = 0.3;
    const double AIR_M = 0.25;  // this much higher than at rest: the wheels are off the ground
    double speed_scale = 1.0;
    double max_time = 0.0;  // RACINGLINE_MAX_TIME_S: give up (exit EXIT_TIMED_OUT) after this
    FILE *logf = nullptr;
    double last_log = -1.0;
    int last_laps = 0;
    int last_lead_laps = 0;
    double clutch_time = 0.0;
    double edge_min = 1e9;  // the least distance of a corner of the car inside an edge so far
    double edge_win = 1e9;  // the same since the last log row
    double eng_brake = 0.33, tickover = 94.0, revs_max = 1047.0;  // simuv2's engine braking
    bool driven[4] = {false, false, true, true};
    double slip_peak = 0.2;  // the combined slip at the peak of the tyres' magic formula
    double front_slip_peak = 0.2;  // and of the front tyres'
    double tc_sx = 0.0, tc_sy = 0.0;  // the driven wheels' worst longitudinal and side slip (log)
    double v_ref_log = 0.0;

    // controller gains (tuned on a grid of test races: 7 tracks x 2 classes x 6 grips); all but
    // the constants can be set by RACINGLINE_GAINS
    const double T_PREVIEW = 0.12;  // s: plan speed read ahead (actuator lag)
    const double A_NORM = 12.0;     // m/s^2: plan acceleration -> pedal (feed-forward)
    double K_V = 0.35;              // 1/(m/s): speed error -> pedal
    double K_I = 0.05;              // 1/m: speed error integral -> pedal
    double I_MAX = 0.6;             // the integral's share of the pedal at most
    double LAP1_SCALE = 0.9;        // the plan's speeds on the first lap (from the grid) scaled
    double T_STEER = 0.10;          // s: curvature feed-forward ahead
    double K_P = 0.1;               // rad/m: lateral error feedback
    double X_LA = 16.0;             // m: lookahead of the error along the course error
    double LAT_CAP = 3.0;           // m: the lateral error the feedback acts on at most
    double FB_CAP = 0.25;           // rad: the feedback's steering angle at most
    double K_R = 0.1;               // s: yaw-rate feedback (rad of steering per rad/s)
    double TC_FRAC = 1.0;           // traction control: the driven wheels' slip kept inside this
                                    // fraction of the friction circle in slip space
    double TC_RANGE = 0.08;         // slip beyond that over which the throttle goes to nothing
    double OUT0 = 0.3;              // m: running this far wide of the line in a curve lifts,
    double OUT_RANGE = 1.5;         // fully this much further
    const double LIFT_V = 15.0;     // m/s: the lift not below this (a grid slot 2.5 m off the
                                    // line in a curve: g-track-1's slot 9 stood still for 30 s)
    double K_AY = 0.003;            // rad/(m/s^2): the lateral acceleration the line takes at the
                                    // car's speed -> steering (the tyres' slip angle, forward)
    double SLIP_CAP = 0.08;         // rad: that feed-forward at most (at high speed the downforce
                                    // carries the lateral acceleration with less slip)
    // K_P and K_AY (were 0.06 and 0.0015, no cap) retuned under the car model's plans: on 18 test
    // races (10 tracks, both classes, each at its calibrated grip of the car model's bench, no
    // grip map) 12 clean instead of 8, and 0.04-0.78 s faster on the 8 clean both ways: the car
    // ran wide of the line out of the corners and the lift for it cut the throttle below the
    // plan's speed; the cap keeps car1-ow1 on its line in e-track-4's sweepers (tests/test_torcs)
    double FRONT_SLIP = 1.15;       // the front tyres' slip angle at most this many times their
                                    // peak's (0: no cap), above FRONT_SLIP_V; at grips 0.95 and
                                    // 1.0 on 7 tracks x 2 classes (bench_torcs_gap) the robot
                                    // without it wound the steering to full lock in an
                                    // understeer (forza in car1-trb1 crashed at both)
    double FRONT_SLIP_V = 10.0;     // m/s
    double FULL_AY = 8.0;           // m/s^2: where the plan takes less lateral acceleration than
                                    // this and is not braking, the pedal is full while the car
                                    // is below the plan's speed (0: never): on a straight the
                                    // feedback alone held car1-ow1 0.7 m/s under its plan at
                                    // 0.92 of the pedal on forza (the plan's top speed is the
                                    // car's terminal speed, where the feed-forward is nil)
    double speed_int = 0.0;         // the speed integral's state

    double wrap(double a) {
        while (a > M_PI) a -= 2.0 * M_PI;
        while (a < -M_PI) a += 2.0 * M_PI;
        return a;
    }

    static const int BRAKE_BINS = 20;
    double plan_brake[BRAKE_BINS] = {0.0};  // the plan's braking at speed (`load_line`)

    // the braking the robot counts on down to speed vo (behind a car at vo; for the inside of
    // a curve or a pass line's speed vo ahead): BRAKE_T, or with FOLLOW_B > 0 that share of
    // the plan's own braking at vo where it is harder (both cars can brake as hard as the
    // car's grip lets the plan: BRAKE_T's 6 m/s^2 held the robot 30-80 m behind a car of its
    // pace for laps, braking for it whenever it braked, and began a braking-zone pass on the
    // inside braking 100 m before the car it meant to pass)
    double brake_at(double vo) const {
        if (FOLLOW_B <= 0.0) return BRAKE_T;
        int b = std::max(0, std::min((int)(vo / 5.0), BRAKE_BINS - 1));
        return std::max(BRAKE_T, FOLLOW_B * plan_brake[b]);
    }

    bool load_line(const char *path) {
        FILE *f = fopen(path, "r");
        if (!f) return false;
        char buf[512];
        if (!fgets(buf, sizeof buf, f)) { fclose(f); return false; }  // header
        double x, y, v, q[4];
        size_t with_pass = 0;
        while (fgets(buf, sizeof buf, f)) {
            int got = sscanf(buf, "%lf,%lf,%lf,%lf,%lf,%lf,%lf", &x, &y, &v, &q[0], &q[1], &q[2],
                             &q[3]);
            if (got < 3) continue;
            line.x.push_back(x);
            line.y.push_back(y);
            line.v.push_back(v);
            if (got == 7) {
                with_pass++;
                line.pl.push_back(q[0]);
                line.vl.push_back(q[1]);
                line.pr.push_back(q[2]);
                line.vr.push_back(q[3]);
            }
        }
        fclose(f);
        size_t n = line.x.size();
        if (n < 4) return false;
        if (with_pass != n) line.pl.clear(), line.vl.clear(), line.pr.clear(), line.vr.clear();
        line.s.assign(n + 1, 0.0);
        for (size_t i = 0; i < n; i++) {
            size_t j = (i + 1) % n;
            line.s[i + 1] = line.s[i] + hypot(line.x[j] - line.x[i], line.y[j] - line.y[i]);
        }
        line.length = line.s[n];
        line.kappa.assign(n, 0.0);
        line.heading.assign(n, 0.0);
        line.accel.assign(n, 0.0);
        for (size_t i = 0; i < n; i++) {
            size_t p = (i + n - 1) % n, j = (i + 1) % n;
            double ax = line.x[i] - line.x[p], ay = line.y[i] - line.y[p];
            double bx = line.x[j] - line.x[i], by = line.y[j] - line.y[i];
            double cx = line.x[j] - line.x[p], cy = line.y[j] - line.y[p];
            double cross = ax * by - ay * bx;
            line.kappa[i] = 2.0 * cross / (hypot(ax, ay) * hypot(bx, by) * hypot(cx, cy));
            line.heading[i] = atan2(cy, cx);
            double d = hypot(bx, by);
            line.accel[i] = (line.v[j] * line.v[j] - line.v[i] * line.v[i]) / (2.0 * d);
        }
        // the plan's braking by speed: the median deceleration where it brakes harder than
        // BZ_DECEL, in 5 m/s bins (a bin without braking takes the next slower one's)
        std::vector<std::vector<double>> bins(BRAKE_BINS);
        for (size_t i = 0; i < n; i++) {
            if (line.accel[i] >= -BZ_DECEL) continue;
            size_t b = std::min((size_t)(line.v[i] / 5.0), (size_t)BRAKE_BINS - 1);
            bins[b].push_back(-line.accel[i]);
        }
        double last = 0.0;
        for (int b = 0; b < BRAKE_BINS; b++) {
            if (!bins[b].empty()) {
                std::nth_element(bins[b].begin(), bins[b].begin() + bins[b].size() / 2,
                                 bins[b].end());
                last = bins[b][bins[b].size() / 2];
            }
            plan_brake[b] = last;
        }
        return true;
    }

    // index of segment holding arc length s, and the fraction along it
    void locate(double s, size_t &i, double &f) {
        size_t n = line.x.size();
        s = fmod(s, line.length);
        if (s < 0) s += line.length;
        size_t lo = 0, hi = n;
        while (hi - lo > 1) {
            size_t mid = (lo + hi) / 2;
            if (line.s[mid] <= s) lo = mid; else hi = mid;
        }
        i = lo;
        f = (s - line.s[lo]) / (line.s[lo + 1] - line.s[lo]);
    }

    double at(const std::vector<double> &a, double s) {
        size_t i;
        double f;
        locate(s, i, f);
        return a[i] + f * (a[(i + 1) % a.size()] - a[i]);
    }

    // nearest-segment projection of (qx, qy) on the line, over the segments hint + k, k in
    // [k0, k1)
    void nearest(double qx, double qy, size_t hint, long k0, long k1, double &s_out,
                 double &lat_out, size_t &seg_out) {
        size_t n = line.x.size();
        double best = 1e300;
        for (long k = k0; k < k1; k++) {
            size_t i = (size_t)(((long)hint + k + 10 * (long)n) % (long)n), j = (i + 1) % n;
            double ex = line.x[j] - line.x[i], ey = line.y[j] - line.y[i];
            double l2 = ex * ex + ey * ey;
            double f = ((qx - line.x[i]) * ex + (qy - line.y[i]) * ey) / l2;
            f = f < 0 ? 0 : (f > 1 ? 1 : f);
            double dx = qx - line.x[i] - f * ex, dy = qy - line.y[i] - f * ey;
            double d2 = dx * dx + dy * dy;
            if (d2 < best) {
                best = d2;
                seg_out = i;
                s_out = line.s[i] + f * sqrt(l2);
                lat_out = (ex * (qy - line.y[i]) - ey * (qx - line.x[i])) / sqrt(l2);
            }
        }
    }

    // the car's projection, searched around the last one
    void project(double qx, double qy, double &s_out, double &lat_out, size_t &seg_out) {
        nearest(qx, qy, (size_t)near_idx, -10, 40, s_out, lat_out, seg_out);
        near_idx = (int)seg_out;
    }

    void global_nearest(double qx, double qy) {
        double best = 1e300;
        for (size_t i = 0; i < line.x.size(); i++) {
            double d = hypot(qx - line.x[i], qy - line.y[i]);
            if (d < best) { best = d; near_idx = (int)i; }
        }
    }

    // traffic (issue 19): the other cars, seen on racingline's line. A car ahead on the path the
    // robot means to take caps its speed so that it can brake to that car's speed at BRAKE_T
    // before closing to GAP_M behind it; where the robot is faster and the line stays gentle
    // over the whole pass (`pass_feasible`), it moves over to pass at a car's width and
    // PASS_SIDE_M beside it, on the side with room, at most OFFSET_RATE m/s sideways; it moves
    // back to its line when the way back is clear. A car alongside bounds its offset on that
    // side; a car stuck in a race backs out (STUCK_S, REVERSE_S).
    double GAP_M = 2.0;         // m: the gap kept behind a car (beyond a car's length)
    // m/s^2: the braking the follow cap counts on (and the braking for an offset's inside
    // and a pass line's speeds): 14 since stop 36, 6 before stop 35, which held the robot
    // 30-80 m behind a car of its pace for laps (bench_torcs_field with the pass held: first
    // 11 of 42 at 6, 17 at 10, 21 at 14; mean place 2.76, 2.31, 2.29; contacts 268, 347, 368)
    double BRAKE_T = 14.0;
    double LAP1_GAP_M = 8.0;    // m: GAP_M on the first lap (in the pack; < 0: GAP_M), and
    double LAP1_PASS_S = 30.0;  // s: no pass before this much race time (<= 0: from the start)
    // (with both, bench_torcs_field's contacts 436 -> 287 and damage 55923 -> 40127 points
    // over its 42 races, first 13 -> 14: most contacts came in the pack of the first lap)
    const double LOOK_M = 80.0;       // m: cars this far ahead on the line are seen
    double PASS_SIDE_M = 0.8;   // m: room left beside a car passed
    double PASS_KAPPA = 0.006;  // 1/m: a pass only where the line is gentler than this
    double PASS_AHEAD_M = 30.0;   // m: beyond the pass, gentle still
    double PASS_MAX_M = 400.0;    // m: no pass that takes longer than this
    double PASS_DV = 1.0;         // m/s: no pass without this much more speed
    double SLOW_FRAC = 0.5;       // a car slower than this share of the robot's speed or 3 m/s
                                  // (crashed, spun or stuck) is passed wherever there is room,
                                  // the line gentle or not, SLOW_SIDE_M beside it
    double SLOW_SIDE_M = 0.3;
    const double SLOW_AFTER_S = 8.0;      // s: not at the start, where every car is slow
    const double SLOW_SQUEEZE_MPS = 8.0;  // m/s: squeezed by a slow car, 3 m/s less than this
    double PASS_AY = 0.0;         // m/s^2: with it, a pass where the plan's lateral acceleration
                                  // stays below this instead of the curvature below PASS_KAPPA
    double OFFSET_RATE = 3.0;   // m/s: how fast the robot moves across the track
    double PASS_GAP_M = 40.0;   // m: a pass begins this close behind a car
    const double STUCK_S = 2.0;       // s: stuck this long before backing out
    const double REVERSE_S = 3.0;     // s: backing out at most this long
    double stuck_time = 0.0, reverse_until = -1.0;
    const double EDGE_M = 0.5;        // m: room kept to an edge while passing
    double offset = 0.0;              // the robot's lateral offset from its line (left +)
    const double PASS_CLEAR_M = 3.0;  // m: a pass is done when the car passed is this far behind
    int pass_car = -1;                // the car being passed (its tCarElt index), -1: none
    double pass_bz = -1.0;            // a braking-zone pass: where the braking begins (line s)
    const double INSIDE_LOOK_M = 120.0;  // m: the inside of a curve this far ahead slows it
    double BZ_PASS = 0.0;         // 1: passes on the inside into a braking zone (off: 0)
    // 1: a car in front within a car's length whose footprint overlaps the robot's across the
    // track (now or in T_PRED) caps its speed at that car's less NOSE_DV, also while it is
    // being passed (0: off, the default). Without it the robot, alongside in a pass begun behind
    // a car that then moved across, drove on at full throttle into its tail: on g-track-2 /
    // car1-trb1, 1800 of the race's 2128 points of damage in one second. Over bench_torcs_field
    // (against 8af4652's defaults): no damage in 11 races (7), contacts 179 (287), damage 30128
    // points (40127), but first in 10 (14), mean place 2.83 (2.57), and the win test's race
    // with a contact (a car on the outside turned in across the robot)
    double NOSE_CAP = 0.0;
    const double NOSE_DV = 1.0;
    // 1: into a braking zone (the plan braking harder than BZ_DECEL within ZONE_AHEAD_M past
    // a car ahead), a car less than ZONE_GAP_M ahead is followed wherever it is across the
    // track, and one alongside with its centre ahead of the robot's is let go (its speed less
    // NOSE_DV): the robots brake earlier than the plan and turn in across the track, onto a
    // robot that arrived beside them on the inside (0: off, the default: with NOSE_CAP, over
    // bench_torcs_field first 5 of 42, contacts 510, mean place 3.57; the pass it cuts short
    // is where the robot gains its places)
    double ZONE_FOLLOW = 0.0;
    const double ZONE_GAP_M = 30.0, ZONE_AHEAD_M = 60.0;
    // 1: with the line's pass lines, a pass is feasible where that side's pass line is faster
    // than the car passed over the pass (`pass_line_feasible`), not only on a gentle stretch;
    // the robot steers at least as far over as the pass line PASS_LINE_T ahead and keeps to
    // its speeds while it passes (0: off)
    double PASS_LINES = 0.0;
    // 1: no pass that would not be done (PASS_CLEAR_M past the car, and PASS_AHEAD_M more)
    // before the plan brakes harder than BZ_DECEL: the robots brake earlier than racingline's
    // plan, and a pass still alongside into the braking zone ends beside a car turning in
    double PASS_NO_BRAKE = 0.0;
    double FOLLOW_B = 0.0;        // (`brake_at`; 0: BRAKE_T)
    // 1: a pass is judged on the car's own speeds ahead (`pass_predicted`): each car's speed
    // along the line as the robot last saw it there, by PROF_M, foresees where the car will
    // brake and how fast it takes the corners (a car that brakes earlier than the plan is
    // passed into the corner, on the side with room); 0: on its speed now and a gentle line
    // (`pass_feasible`, the default)
    double PREDICT = 0.0;
    const double PROF_M = 4.0;
    const double PROF_AGE_S = 200.0;  // s: a speed seen longer ago is not used (its speed now)
    // a predicted pass begins within PRED_GAP_M (centres) when it is foreseen done, with
    // PRED_MARGIN_M to spare, in PRED_START_S; it is held while foreseen done in PRED_HOLD_S
    double PRED_GAP_M = 25.0, PRED_START_S = 6.0, PRED_MARGIN_M = 3.0, PRED_HOLD_S = 10.0;
    std::vector<float> prof_v[MAX_CARS], prof_t[MAX_CARS], prof_lat[MAX_CARS];
    // the room the robot has for its centre at each PROF_M of the line, left and right of it,
    // as it last drove there (+-1e9: not yet)
    std::vector<float> room_lp, room_rp;
    double T_REACT = 0.0;         // s: the follow gap's reaction time (0: none)
    const double PASS_LINE_T = 1.0;
    const double BZ_GAP_M = 25.0;     // m: a braking-zone pass begins this close behind a car
    const double BZ_LOOK_M = 150.0;   // m: the braking zone's start at most this far ahead,
    const double BZ_MIN_M = 20.0;     // and at least this far (time to move over)
    const double BZ_DECEL = 3.0;      // m/s^2: the plan braking at least this hard
    double pass_dir = 1.0;            // the side it is passed on (+1: its left)
    double cap_log = 1e9;             // the traffic's speed cap (log)
    double gap_ahead = -1.0;          // the gap to the car ahead on its path (log; -1: none)
    double near_gap = 1e9, near_lat = 0.0;  // the nearest car's gap along the line and offset
    double T_PRED = 0.6;        // s: the other cars' motion on and across the line foreseen
    double prev_lo[MAX_CARS], prev_gap[MAX_CARS], prev_t[MAX_CARS];  // each car's last sighting
    bool seen[MAX_CARS] = {false};
    int contacts = 0;                 // episodes of damage rising with a car within reach
    double last_damage = 0.0;
    bool in_contact = false;

    // another car's projection on the line, searched around segment `hint` (the robot's)
    void project_at(double qx, double qy, size_t hint, double &s_out, double &lat_out) {
        size_t seg = hint;
        nearest(qx, qy, hint, -60, 120, s_out, lat_out, seg);
    }

    // the line's largest |kappa| over [s0, s0 + len], or with `lateral` the plan's largest
    // lateral acceleration v^2 |kappa| there
    double line_max(double s0, double len, bool lateral) {
        double m = 0.0;
        for (double d = 0.0; d <= len; d += 2.0) {
            double k = fabs(at(line.kappa, s0 + d));
            if (lateral) {
                double vv = at(line.v, s0 + d);
                k = vv * vv * k;
            }
            m = std::max(m, k);
        }
        return m;
    }

    // whether a pass of a car `gap` ahead (its centre, along the line) at speed vo can be done
    // on a gentle stretch: at the plan's speed v_ref the robot is PASS_CLEAR_M past it after
    // D = v (gap + len + PASS_CLEAR_M) / (v_ref - vo), and the line stays gentler than
    // PASS_KAPPA over D and PASS_AHEAD_M more (at most PASS_MAX_M in all); a car slower than
    // SLOW_FRAC of the robot's speed anywhere
    bool pass_feasible(double sc, double v, double v_ref, double vo, double gap, double len,
                       bool slow) {
        double dv = v_ref - vo;
        if (dv < PASS_DV) return false;
        if (slow) return true;
        double d = std::max(v, 10.0) * (std::max(gap, 0.0) + len + PASS_CLEAR_M) / dv;
        if (d + PASS_AHEAD_M > PASS_MAX_M) return false;
        if (PASS_NO_BRAKE > 0.0 && brakes_within(sc, d + PASS_AHEAD_M)) return false;
        if (PASS_AY > 0.0) return line_max(sc, d + PASS_AHEAD_M, true) < PASS_AY;
        return line_max(sc, d + PASS_AHEAD_M, false) < PASS_KAPPA;
    }

    bool pass_lines_on() const { return PASS_LINES > 0.0 && !line.pl.empty(); }

    size_t prof_bins() const { return (size_t)ceil(line.length / PROF_M); }

    size_t prof_bin(double s, size_t nb) const {
        double u = fmod(s, line.length);
        if (u < 0.0) u += line.length;
        return (size_t)(u / PROF_M) % nb;
    }

    // the bin of car `slot`'s profiles at line s where it was seen there within PROF_AGE_S,
    // else -1
    long prof_fresh(int slot, double s, double now) const {
        if (slot < 0 || slot >= MAX_CARS || prof_v[slot].empty()) return -1;
        size_t b = prof_bin(s, prof_v[slot].size());
        return now - prof_t[slot][b] > PROF_AGE_S ? -1 : (long)b;
    }

    // the plan's speed factor on the inside of a curve at offset o (curvature k): the plan's
    // lateral acceleration kept on the shorter radius (1 outside or on the line)
    static double inside_factor(double o, double k) {
        return o * k > 0.0 ? sqrt(std::max(0.25, 1.0 - fabs(o * k))) : 1.0;
    }

    // car `slot` seen at so, lateral lo, at speed vo (PREDICT)
    void record(int slot, double so, double lo, double vo, double now) {
        if (slot < 0 || slot >= MAX_CARS) return;
        size_t nb = prof_bins();
        if (prof_v[slot].size() != nb) {
            prof_v[slot].assign(nb, 0.0f);
            prof_t[slot].assign(nb, -1e9f);
            prof_lat[slot].assign(nb, 0.0f);
        }
        size_t b = prof_bin(so, nb);
        prof_v[slot][b] = (float)vo;
        prof_t[slot][b] = (float)now;
        prof_lat[slot][b] = (float)lo;
    }

    // the robot's own room at sc (PREDICT)
    void record_room(double sc, double rl, double rr) {
        size_t nb = prof_bins();
        if (room_lp.size() != nb) {
            room_lp.assign(nb, 1e9f);
            room_rp.assign(nb, -1e9f);
        }
        size_t b = prof_bin(sc, nb);
        room_lp[b] = (float)rl;
        room_rp[b] = (float)rr;
    }


    // PREDICT: how much further than car `slot` (gap ahead) a pass has to go, where cars
    // ahead of it follow each other with less than a car's length and 2 GAP_M between them
    // (a train: the robot cannot cut in after the first, so it passes them all), from the
    // gaps of the last sighting
    double train_beyond(int slot, double gap, double len, double now) const {
        double g[MAX_CARS];
        int n = 0;
        for (int k = 0; k < MAX_CARS; k++)
            if (k != slot && seen[k] && now - prev_t[k] < 0.1 && prev_gap[k] > gap)
                g[n++] = prev_gap[k];
        std::sort(g, g + n);
        double last = gap;
        for (int i = 0; i < n && g[i] - last < 2.0 * len + 2.0 * GAP_M; i++) last = g[i];
        return last - gap;
    }

    // PREDICT: whether a pass on side dir of car `slot` (its centre `gap` ahead along the
    // line at so, lateral lo, speed vo) is done, PASS_CLEAR_M and `margin` past it, within
    // PASS_MAX_M and t_max: the robot from its speed v at the plan's speeds (scaled; on the
    // inside of a curve at the plan's lateral acceleration, as it drives there), gaining speed
    // at least at 2 m/s^2 where the plan accelerates less, held to the follow cap's speed behind it until
    // it has moved over (at OFFSET_RATE); the car at its own speeds as last seen along
    // the line; each along the line at its offset, so the outside of a curve is the longer way
    bool pass_predicted(double sc, double v, double scale, double so, double lo, double vo,
                        double gap, double len, double wid, double side_m, double dir,
                        int slot, double now, double t_max, double margin) {
        double off = lo + dir * (wid + side_m);  // the robot's offset beside the car
        double t_move = fabs(off - offset) / OFFSET_RATE;
        double x = 0.0, y = std::max(gap, 0.0), u = v, t = 0.0, o_r = offset;
        const double dt = 0.05;
        size_t nb = room_lp.size();
        while (t < t_max && x < PASS_MAX_M) {
            double s = sc + x;
            double k = at(line.kappa, s);
            // beside the car where it will be across the track, as far as the room goes;
            // alongside without the room, the pass fails (squeezed)
            // the car's lateral and speed where it will be, as last seen there (else now's)
            long pb = prof_fresh(slot, so + (y - gap), now);
            double lo_y = pb < 0 ? lo : prof_lat[slot][pb];
            double want = lo_y + dir * (wid + side_m);
            double step = OFFSET_RATE * dt;
            o_r += std::max(-step, std::min(step, want - o_r));
            if (nb > 0) {
                size_t b = prof_bin(s, nb);
                double rl = room_lp[b], rr = room_rp[b];
                o_r = std::max(rr, std::min(rl, o_r));
                if (fabs(x - y) < len + 1.0 && dir * (o_r - lo_y) < wid + 0.3) return false;
            }
            double vt = at(line.v, s) * scale * inside_factor(o_r, k);
            double acc = std::max(2.0, at(line.accel, s) * scale * scale);
            u = std::min(vt, u + acc * dt);
            double w = pb < 0 ? vo : prof_v[slot][pb];
            if (t < t_move) {  // still behind it: the follow cap's speed
                double free = y - x - len - GAP_M;
                u = std::min(u, free > 0.0 ? sqrt(w * w + 2.0 * brake_at(w) * free) : w);
            }
            double ko = at(line.kappa, sc + y);
            x += u * dt / std::max(0.5, 1.0 - o_r * k);
            y += w * dt / std::max(0.5, 1.0 - lo_y * ko);
            t += dt;
            if (x >= y + len + PASS_CLEAR_M + margin) return true;
        }
        return false;
    }

    // with pass lines: a pass of a car `gap` ahead (at so, lateral lo, speed vo) on side dir is
    // feasible where over the pass (D as in `pass_feasible`, from the pass line's speed here)
    // and PASS_AHEAD_M more that side's pass line is PASS_DV faster than the car passed, taken
    // to keep its share vo / v_plan(so) of the plan's speed, and leaves a car's width and
    // PASS_SIDE_M beside that car's lateral
    bool pass_line_feasible(double sc, double so, double lo, double v, double vo, double gap,
                            double len, double wid, double dir) {
        const std::vector<double> &vp = dir > 0 ? line.vl : line.vr;
        const std::vector<double> &op = dir > 0 ? line.pl : line.pr;
        double dv = at(vp, sc) - vo;
        if (dv < PASS_DV) return false;
        double d = std::max(v, 10.0) * (std::max(gap, 0.0) + len + PASS_CLEAR_M) / dv;
        if (d + PASS_AHEAD_M > PASS_MAX_M) return false;
        if (PASS_NO_BRAKE > 0.0 && brakes_within(sc, d + PASS_AHEAD_M)) return false;
        double r = vo / std::max(1.0, at(line.v, so));
        for (double x = 0.0; x <= d + PASS_AHEAD_M; x += 2.0) {
            if (at(vp, sc + x) < r * at(line.v, sc + x) + PASS_DV) return false;
            if (x >= gap && dir * (at(op, sc + x) - lo) < wid + PASS_SIDE_M - 0.1) return false;
        }
        return true;
    }

    // how far s lies ahead of sc along the line (negative: behind), within half a lap
    double ahead_of(double sc, double s) {
        return fmod(s - sc + 1.5 * line.length, line.length) - 0.5 * line.length;
    }

    // whether the plan brakes harder than BZ_DECEL anywhere over [sc, sc + len]
    bool brakes_within(double sc, double len) {
        for (double d = 0.0; d <= len; d += 2.0)
            if (at(line.accel, sc + d) < -BZ_DECEL) return true;
        return false;
    }

    // a pass's target offset at least as far over as its side's pass line PASS_LINE_T ahead,
    // inside the room there is (rl, rr: the left and right limits)
    double along_pass_line(double target, double sc, double v, double rl, double rr) {
        double o = at(pass_dir > 0 ? line.pl : line.pr, sc + std::max(v, 10.0) * PASS_LINE_T);
        target = pass_dir > 0 ? std::max(target, o) : std::min(target, o);
        return std::max(rr, std::min(rl, target));
    }

    // the next braking zone from sc: where the plan first brakes harder than BZ_DECEL, from
    // BZ_MIN_M to BZ_LOOK_M ahead with a gentle line (PASS_KAPPA) up to it, and the signed
    // curvature of its corner (the largest within 120 m of its start)
    bool braking_zone(double sc, double &bz, double &k_c) {
        for (double d = 0.0; d <= BZ_LOOK_M; d += 2.0) {
            if (at(line.accel, sc + d) >= -BZ_DECEL) continue;
            if (d < BZ_MIN_M || line_max(sc, d, false) >= PASS_KAPPA) return false;
            bz = d;
            k_c = 0.0;
            for (double x = 0.0; x <= 120.0; x += 2.0) {
                double k = at(line.kappa, sc + d + x);
                if (fabs(k) > fabs(k_c)) k_c = k;
            }
            return fabs(k_c) >= PASS_KAPPA;
        }
        return false;
    }

    // the speed cap the cars ahead set and the offset the robot steers for; updates `offset`.
    // A pass, once begun, is held on its side until the car passed is PASS_CLEAR_M behind, or
    // given up while the robot is not yet alongside where the line ahead turns or the side has
    // no room left
    double traffic(tCarElt *car, tSituation *s, double v, double sc, double lat, size_t seg,
                   double v_ref, double scale) {
        double len = car->_dimension_x, wid = car->_dimension_y;
        double cap = 1e9, target = 0.0;
        bool hold = false, side = false, side_fast = false;
        double lb = -1e9, ub = 1e9, squeeze_v = 1e9;  // the bounds cars alongside set
        gap_ahead = -1.0;
        near_gap = 1e9;
        near_lat = 0.0;
        double best_gap = 1e9;
        double room_l = lat + car->_trkPos.toLeft - 0.5 * wid - EDGE_M;
        double room_r = lat - car->_trkPos.toRight + 0.5 * wid + EDGE_M;
        bool near_car = false, passing = false;
        int pass_found = -1;
        if (PREDICT > 0.0) record_room(sc, room_l, room_r);
        for (int k = 0; k < s->_ncars; k++) {
            tCarElt *o = s->cars[k];
            if (o == car || (o->_state & RM_CAR_STATE_NO_SIMU)) continue;
            double dx = o->_pos_X - car->_pos_X, dy = o->_pos_Y - car->_pos_Y;
            double dist = hypot(dx, dy);
            if (dist > LOOK_M + 20.0) continue;
            if (dist < len + 1.0) near_car = true;
            double so = 0.0, lo = 0.0;
            project_at(o->_pos_X, o->_pos_Y, seg, so, lo);
            double gap = ahead_of(sc, so);
            double vo = hypot(o->_speed_X, o->_speed_Y);
            if (PREDICT > 0.0) record(o->index, so, lo, vo, s->currentTime);
            if (fabs(gap) < fabs(near_gap)) { near_gap = gap; near_lat = lo; }
            // a car crashed, spun or stuck (after the start, when all are slow): passed
            // wherever there is room, SLOW_SIDE_M beside it, up to the track's edge
            bool slow = s->currentTime > SLOW_AFTER_S && vo < std::max(3.0, SLOW_FRAC * v);
            double side_m = slow ? SLOW_SIDE_M : PASS_SIDE_M;
            double rl = room_l + (slow ? EDGE_M : 0.0), rr = room_r - (slow ? EDGE_M : 0.0);
            // where it will be in T_PRED, from its last sighting (a car crossing the track, a
            // car closing in): the checks below take the nearer of now and then
            double lo_p = lo, gap_p = gap;
            int slot = o->index;
            if (slot >= 0 && slot < MAX_CARS) {
                double dt = s->currentTime - prev_t[slot];
                if (seen[slot] && dt > 0.0 && dt < 0.25 && fabs(gap - prev_gap[slot]) < 20.0) {
                    lo_p = lo + (lo - prev_lo[slot]) / dt * T_PRED;
                    gap_p = gap + (gap - prev_gap[slot]) / dt * T_PRED;
                }
                seen[slot] = true;
                prev_lo[slot] = lo;
                prev_gap[slot] = gap;
                prev_t[slot] = s->currentTime;
            }
            // in the robot's way: where it is now, or on the path it steers for
            bool now = fabs(lo - lat) < wid + 0.3 || fabs(lo_p - lat) < wid + 0.3;
            bool ahead = fabs(lo - offset) < wid + 0.3 || fabs(lo_p - offset) < wid + 0.3;
            if (o->index == pass_car) {
                pass_found = o->index;
                if (gap < -len - PASS_CLEAR_M) {
                    pass_car = -1;  // passed
                } else {
                    double want = lo + pass_dir * (wid + side_m);
                    bool room = pass_dir > 0 ? want <= rl : want >= rr;
                    bool alongside = gap < len + 1.0;
                    // still feasible by the rule it began by
                    bool feasible;
                    if (pass_bz >= 0.0)  // a braking-zone pass: until the braking begins
                        feasible = ahead_of(sc, pass_bz) > 0.0;
                    else if (pass_lines_on() && !slow)
                        feasible = pass_line_feasible(sc, so, lo, v, vo, gap, len, wid,
                                                      pass_dir);
                    else if (PREDICT > 0.0 && !slow)
                        feasible = pass_predicted(sc, v, scale, so, lo, vo, gap, len, wid,
                                                  side_m, pass_dir, o->index, s->currentTime,
                                                  PRED_HOLD_S, train_beyond(o->index, gap, len,
                                                                            s->currentTime));
                    else
                        feasible = pass_feasible(sc, v, v_ref, vo, gap, len, slow);
                    if (!alongside && (!room || !feasible)) {
                        pass_car = -1;  // given up: back in behind it
                    } else {
                        passing = true;
                        target = room ? want : (pass_dir > 0 ? rl : rr);
                        if (pass_lines_on() && !slow) target = along_pass_line(target, sc, v,
                                                                                rl, rr);
                        // out of the robot's way it sets no cap; alongside it bounds the
                        // robot's offset and squeezes it back as any car alongside does
                        // (below), and is not followed
                        if (!now && !alongside) continue;
                    }
                }
            }
            bool beside_now = gap > -len - 1.0 && gap < len + 1.0;
            bool zone = ZONE_FOLLOW > 0.0 && !slow && gap > 0.0 && gap < ZONE_GAP_M &&
                        brakes_within(sc, gap + ZONE_AHEAD_M);
            if (beside_now || (gap_p > -len - 1.0 && gap_p < len + 1.0)) {
                // alongside, or about to be: leave it a car's width and PASS_SIDE_M, moving away
                // from it where there is room, else dropping back; keep the offset if the car
                // is between it and the line
                double sep = lo - lat, sep_p = lo_p - lat;
                if (std::min(fabs(sep), fabs(sep_p)) < wid + side_m || sep * sep_p < 0.0) {
                    // a bound on the robot's offset on the side it is: never towards the car
                    side = true;
                    if (sep > 0.0) ub = std::min(ub, std::min(lo, lo_p) - wid - side_m);
                    else lb = std::max(lb, std::max(lo, lo_p) + wid + side_m);
                    if (gap > 0.0) squeeze_v = std::min(squeeze_v, slow ? SLOW_SQUEEZE_MPS : vo);
                    if (!slow) side_fast = true;
                }
                if ((lo - offset) * (0.0 - offset) > 0.0 && fabs(lo - offset) < wid + side_m)
                    hold = true;
                if (NOSE_CAP > 0.0 && gap > 0.0 && std::min(fabs(sep), fabs(sep_p)) < wid)
                    cap = std::min(cap, std::max(0.0, vo - NOSE_DV));  // its tail in the way
                if (zone && beside_now)
                    cap = std::min(cap, std::max(0.0, vo - NOSE_DV));  // its corner
                if (beside_now) continue;
            }
            if (gap <= 0.0 || gap > LOOK_M || !(now || ahead || zone)) continue;
            double free = gap - len - (car->_laps <= 1 && LAP1_GAP_M >= 0.0 ? LAP1_GAP_M : GAP_M);
            // T_REACT: the gap the robot covers before its braking takes hold, kept too
            free -= T_REACT * v;
            double vc = free > 0.0 ? sqrt(vo * vo + 2.0 * brake_at(vo) * free)
                                   : std::max(0.0, vo - 2.0);
            if (gap < best_gap) { best_gap = gap; gap_ahead = gap - len; }
            bool may_pass = LAP1_PASS_S <= 0.0 || s->currentTime >= LAP1_PASS_S;
            bool lines = pass_lines_on() && !slow;
            bool pred = PREDICT > 0.0 && !slow && !lines;
            if (may_pass && pass_car < 0 && !passing && gap < PASS_GAP_M &&
                (pred || (v_ref > vo + 0.5 &&
                          (lines || pass_feasible(sc, v, v_ref, vo, gap, len, slow))))) {
                double left = lo + wid + side_m, right = lo - wid - side_m;
                bool ok_l = left <= rl, ok_r = right >= rr;
                if (lines) {  // each side on its own pass line
                    ok_l = ok_l && pass_line_feasible(sc, so, lo, v, vo, gap, len, wid, 1.0);
                    ok_r = ok_r && pass_line_feasible(sc, so, lo, v, vo, gap, len, wid, -1.0);
                }
                if (pred) {  // each side on the car's own speeds ahead, past its train
                    double m = PRED_MARGIN_M + train_beyond(o->index, gap, len, s->currentTime);
                    ok_l = ok_l && gap < PRED_GAP_M &&
                           pass_predicted(sc, v, scale, so, lo, vo, gap, len, wid, side_m, 1.0,
                                          o->index, s->currentTime, PRED_START_S, m);
                    ok_r = ok_r && gap < PRED_GAP_M &&
                           pass_predicted(sc, v, scale, so, lo, vo, gap, len, wid, side_m, -1.0,
                                          o->index, s->currentTime, PRED_START_S, m);
                }
                if (ok_l || ok_r) {
                    pass_dir = (ok_l && (!ok_r || fabs(left) < fabs(right))) ? 1.0 : -1.0;
                    pass_car = o->index;
                    pass_found = o->index;  // held from the next step on
                    pass_bz = -1.0;
                    passing = true;
                    target = pass_dir > 0 ? left : right;
                    if (lines) target = along_pass_line(target, sc, v, rl, rr);
                    if (!now) continue;  // out of its way already: no cap from this car
                }
            }
            double bz = 0.0, k_c = 0.0;
            if (may_pass && pass_car < 0 && !passing && BZ_PASS > 0.0 && !slow &&
                gap < BZ_GAP_M &&
                braking_zone(sc, bz, k_c)) {
                // into a braking zone close behind a car: alongside it on the corner's inside
                // before the braking begins, the robot's later braking takes the corner
                double dir = k_c > 0.0 ? 1.0 : -1.0;
                double want = lo + dir * (wid + PASS_SIDE_M);
                if (dir > 0 ? want <= room_l : want >= room_r) {
                    pass_dir = dir;
                    pass_car = o->index;
                    pass_found = o->index;
                    pass_bz = fmod(sc + bz, line.length);
                    passing = true;
                    target = want;
                    if (!now) continue;
                }
            }
            cap = std::min(cap, vc);
        }
        if (pass_found < 0 && pass_car >= 0) pass_car = -1;  // the car passed is out of sight
        if (!passing) target = hold ? offset : 0.0;
        if (side) {
            // keep clear of the cars alongside; squeezed (no room between them, or between
            // one and an edge), drop back behind the one ahead
            lb = std::max(lb, side_fast ? room_r : room_r - EDGE_M);
            ub = std::min(ub, side_fast ? room_l : room_l + EDGE_M);
            if (lb <= ub) target = std::max(lb, std::min(ub, target));
            else cap = std::min(cap, std::max(0.0, std::min(squeeze_v, v) - 3.0));
        }
        double step = OFFSET_RATE * s->deltaTime;
        offset += std::max(-step, std::min(step, target - offset));
        // contacts: the damage rising with another car within reach
        bool rising = car->_dammage > last_damage;
        if (rising && near_car && !in_contact) contacts++;
        in_contact = rising && near_car;
        last_damage = car->_dammage;
        return cap;
    }

    void export_track(tTrack *track, const char *path) {
        FILE *f = fopen(path, "w");
        if (!f) _exit(3);
        fprintf(f, "x_m,y_m,w_tr_right_m,w_tr_left_m,friction,z_m,z_right_m,z_left_m\n");
        tTrackSeg *first = track->seg->next, *seg = first;
        do {
            int steps = (int)ceil(seg->length / 1.0);
            if (steps < 1) steps = 1;
            for (int k = 0; k < steps; k++) {
                double frac = (double)k / steps;
                tTrkLocPos p;
                p.seg = seg;
                p.type = TR_LPOS_MAIN;
                p.toStart = (tdble)(frac * (seg->type == TR_STR ? seg->length : seg->arc));
                p.toMiddle = 0.0;
                tdble X, Y;
                RtTrackLocal2Global(&p, &X, &Y, TR_TOMIDDLE);
                double w = RtTrackGetWidth(seg, p.toStart);
                // RtTrackHeightL reads toRight (the distance from the right edge), not toMiddle
                p.toRight = (tdble)(0.5 * w);
                double zc = RtTrackHeightL(&p);
                p.toRight = 0.0;
                double zr = RtTrackHeightL(&p);
                p.toRight = (tdble)w;
                double zl = RtTrackHeightL(&p);
                fprintf(f, "%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f\n", X, Y, 0.5 * w, 0.5 * w,
                        seg->surface->kFriction, zc, zr, zl);
            }
            seg = seg->next;
        } while (seg != first);
        fclose(f);
        _exit(0);
    }

    int shift(tCarElt *car) {
        if (car->_gear <= 0) return 1;
        const double SHIFT = 0.95, MARGIN = 4.0;
        double wr = car->_wheelRadius(REAR_RGT);
        double gr_up = car->_gearRatio[car->_gear + car->_gearOffset];
        double omega = car->_enginerpmRedLine / gr_up;
        if (car->_gear < car->_gearNb - 1 && omega * wr * SHIFT < car->_speed_x)
            return car->_gear + 1;
        if (car->_gear > 1) {
            double gr_down = car->_gearRatio[car->_gear + car->_gearOffset - 1];
            omega = car->_enginerpmRedLine / gr_down;
            if (omega * wr * SHIFT > car->_speed_x + MARGIN) return car->_gear - 1;
        }
        return car->_gear;
    }

    void initTrack(int index, tTrack *track, void *carHandle, void **carParmHandle, tSituation *s) {
        // RACINGLINE_SETUP: a car setup (a params file of the car's sections, as TORCS's robots
        // ship them) that TORCS merges over the car's own figures within their ranges
        const char *su = env("RACINGLINE_SETUP");
        *carParmHandle = (su && *su) ? GfParmReadFile(su, GFPARM_RMODE_STD) : nullptr;
        const char *exp = env("RACINGLINE_EXPORT");
        if (exp && *exp) export_track(track, exp);
        const char *lp = env("RACINGLINE_LINE");
        have_line = lp && load_line(lp);
        if (!have_line) fprintf(stderr, "racingline robot: no line (RACINGLINE_LINE=%s)\n",
                                lp ? lp : "");
        // RACINGLINE_GAINS=NAME=VALUE,...: the controller's gains (tuning runs)
        const char *gains = env("RACINGLINE_GAINS");
        if (gains) {
            std::string g(gains);
            size_t pos = 0;
            while (pos < g.size()) {
                size_t end = g.find(',', pos);
                if (end == std::string::npos) end = g.size();
                std::string item = g.substr(pos, end - pos);
                size_t eq = item.find('=');
                if (eq != std::string::npos) {
                    std::string k = item.substr(0, eq);
                    double val = atof(item.c_str() + eq + 1);
                    if (k == "K_P") K_P = val; else if (k == "X_LA") X_LA = val;
                    else if (k == "LAT_CAP") LAT_CAP = val; else if (k == "FB_CAP") FB_CAP = val;
                    else if (k == "TC_FRAC") TC_FRAC = val; else if (k == "TC_RANGE") TC_RANGE = val;
                    else if (k == "T_STEER") T_STEER = val; else if (k == "K_V") K_V = val;
                    else if (k == "K_R") K_R = val;
                    else if (k == "K_I") K_I = val; else if (k == "I_MAX") I_MAX = val;
                    else if (k == "LAP1_SCALE") LAP1_SCALE = val; else if (k == "OUT0") OUT0 = val;
                    else if (k == "OUT_RANGE") OUT_RANGE = val;
                    else if (k == "K_AY") K_AY = val; else if (k == "SLIP_CAP") SLIP_CAP = val;
                    else if (k == "FRONT_SLIP") FRONT_SLIP = val;
                    else if (k == "FRONT_SLIP_V") FRONT_SLIP_V = val;
                    else if (k == "FULL_AY") FULL_AY = val;
                    else if (k == "GAP_M") GAP_M = val; else if (k == "BRAKE_T") BRAKE_T = val;
                    else if (k == "PASS_SIDE_M") PASS_SIDE_M = val;
                    else if (k == "PASS_KAPPA") PASS_KAPPA = val;
                    else if (k == "PASS_AHEAD_M") PASS_AHEAD_M = val;
                    else if (k == "OFFSET_RATE") OFFSET_RATE = val;
                    else if (k == "T_PRED") T_PRED = val;
                    else if (k == "PASS_GAP_M") PASS_GAP_M = val;
                    else if (k == "PASS_MAX_M") PASS_MAX_M = val;
                    else if (k == "PASS_DV") PASS_DV = val;
                    else if (k == "PREDICT") PREDICT = val;
                    else if (k == "PRED_GAP_M") PRED_GAP_M = val;
                    else if (k == "PRED_START_S") PRED_START_S = val;
                    else if (k == "PRED_MARGIN_M") PRED_MARGIN_M = val;
                    else if (k == "PRED_HOLD_S") PRED_HOLD_S = val;
                    else if (k == "PASS_AY") PASS_AY = val;
                    else if (k == "SLOW_FRAC") SLOW_FRAC = val;
                    else if (k == "SLOW_SIDE_M") SLOW_SIDE_M = val;
                    else if (k == "BZ_PASS") BZ_PASS = val;
                    else if (k == "NOSE_CAP") NOSE_CAP = val;
                    else if (k == "ZONE_FOLLOW") ZONE_FOLLOW = val;
                    else if (k == "PASS_LINES") PASS_LINES = val;
                    else if (k == "PASS_NO_BRAKE") PASS_NO_BRAKE = val;
                    else if (k == "FOLLOW_B") FOLLOW_B = val;
                    else if (k == "T_REACT") T_REACT = val;
                    else if (k == "LAP1_GAP_M") LAP1_GAP_M = val;
                    else if (k == "LAP1_PASS_S") LAP1_PASS_S = val;
                    else fprintf(stderr, "racingline robot: unknown gain %s\n", k.c_str());
                }
                pos = end + 1;
            }
        }
        const char *sc = env("RACINGLINE_SPEED_SCALE");
        if (sc) speed_scale = atof(sc);
        const char *mt = env("RACINGLINE_MAX_TIME_S");
        if (mt) max_time = atof(mt);
    }

    // simuv2's magic formula (wheel.cpp) for the tyre of section `sect`: its peak in the combined
    // slip s
    double peak_slip(tCarElt *car, const char *sect) {
        double ca = GfParmGetNum(car->_carHandle, sect, PRM_CA, nullptr, 30.0f);
        double rf = std::max(0.1, std::min(1.0, (double)GfParmGetNum(car->_carHandle, sect,
                                                                     PRM_RFACTOR, nullptr, 0.8f)));
        double ef = std::min(1.0, (double)GfParmGetNum(car->_carHandle, sect, PRM_EFACTOR,
                                                       nullptr, 0.7f));
        double mfc = 2.0 - asin(rf) * 2.0 / M_PI, mfb = ca / mfc, best = -1.0, peak = 0.2;
        for (double sl = 0.005; sl < 1.5; sl += 0.001) {
            double bx = mfb * sl, fm = sin(mfc * atan(bx * (1.0 - ef) + ef * atan(bx)));
            if (fm > best) { best = fm; peak = sl; }
        }
        return peak;
    }

    void newRace(int index, tCarElt *car, tSituation *s) {
        double xf = GfParmGetNum(car->_carHandle, SECT_FRNTAXLE, PRM_XPOS, nullptr, 1.3f);
        double xr = GfParmGetNum(car->_carHandle, SECT_REARAXLE, PRM_XPOS, nullptr, -1.3f);
        wheelbase = xf - xr;
        front_arm = wheelbase * (1.0 - GfParmGetNum(car->_carHandle, SECT_CAR, PRM_FRWEIGHTREP,
                                                    nullptr, 0.5f));
        // GfParmGetNum gives SI units: rad/s for the rpm figures
        eng_brake = GfParmGetNum(car->_carHandle, SECT_ENGINE, PRM_ENGBRKCOEFF, nullptr, 0.33f);
        tickover = GfParmGetNum(car->_carHandle, SECT_ENGINE, PRM_TICKOVER, nullptr, 94.0f);
        revs_max = GfParmGetNum(car->_carHandle, SECT_ENGINE, PRM_REVSMAX, nullptr, 1047.0f);
        const char *dt = GfParmGetStr(car->_carHandle, SECT_DRIVETRAIN, PRM_TYPE, VAL_TRANS_RWD);
        bool fwd = strcmp(dt, VAL_TRANS_FWD) == 0, awd = strcmp(dt, VAL_TRANS_4WD) == 0;
        for (int i = 0; i < 4; i++) driven[i] = awd || (i < 2 ? fwd : !fwd);
        slip_peak = peak_slip(car, SECT_REARRGTWHEEL);
        front_slip_peak = peak_slip(car, SECT_FRNTRGTWHEEL);
        const char *lg = env("RACINGLINE_LOG");
        if (lg && *lg) {
            logf = fopen(lg, "w");
            if (logf) fprintf(logf, "t_s,lap,dist_m,x_m,y_m,yaw_rad,v_mps,ax_mps2,ay_mps2,gear,rpm,"
                                    "throttle,brake,steer,lateral_error_m,to_middle_m,to_left_m,"
                                    "to_right_m,edge_m,edge_min_m,air_m,damage,last_lap_s,best_lap_s,"
                                    "slip_x,slip_y,v_ref_mps,race_pos,offset_m,gap_ahead_m,"
                                    "contacts,leader_slot,leader_laps,near_gap_m,near_lat_m,pass_car,"
                                    "cap_mps\n");
        }
        if (have_line) global_nearest(car->_pos_X, car->_pos_Y);
        last_laps = car->_laps;
    }

    void drive(int index, tCarElt *car, tSituation *s) {
        memset(&car->ctrl, 0, sizeof(tCarCtrl));
        bool broken = !std::isfinite(car->_pos_X) || !std::isfinite(car->_pos_Y);
        if ((max_time > 0.0 && s->currentTime > max_time) || broken) {
            // stuck or far too slow (TORCS would go on until the laps are done), or the car's
            // state gone to NaN after a violent crash (simuv2 then crawls): stop here; the log
            // tells what happened
            close_all_logs();
            _exit(EXIT_TIMED_OUT);
        }
        if (!have_line) {
            car->_brakeCmd = 1.0;
            return;
        }
        double vx_g = car->_speed_X, vy_g = car->_speed_Y;
        double v = hypot(vx_g, vy_g);
        double sc = 0.0, lat = 0.0;
        size_t seg = 0;
        project(car->_pos_X, car->_pos_Y, sc, lat, seg);
        // speed
        double sp = sc + std::max(v, 1.0) * T_PREVIEW;
        double scale = speed_scale * (car->_laps <= 1 ? LAP1_SCALE : 1.0);
        double v_ref = at(line.v, sp) * scale;
        double a_ff = at(line.accel, sp) * scale * scale;
        double cap = s->_ncars > 1 ? traffic(car, s, v, sc, lat, seg, v_ref, scale) : 1e9;
        cap_log = cap;
        if (cap < v_ref) {  // a car ahead: no faster than lets the robot brake to its speed
            v_ref = cap;
            a_ff = std::min(a_ff, 0.0);
        }
        if (pass_lines_on() && pass_car >= 0 && pass_bz < 0.0) {
            // passing on a pass line: its speeds, braked for at BRAKE_T from INSIDE_LOOK_M
            const std::vector<double> &vp = pass_dir > 0 ? line.vl : line.vr;
            double v_pl = 1e9;
            for (double x = 0.0; x <= INSIDE_LOOK_M; x += 5.0) {
                double vc = at(vp, sp + x) * scale;
                v_pl = std::min(v_pl, sqrt(vc * vc + 2.0 * brake_at(vc) * x));
            }
            if (v_pl < v_ref) {
                v_ref = v_pl;
                a_ff = std::min(a_ff, 0.0);
            }
        }
        lat -= offset;  // the robot steers for its line moved over by the pass's offset
        // moved to the inside of a curve the radius is shorter: the plan's lateral
        // acceleration there is kept (v^2 (1 / R) stays, R less the offset), and the robot
        // brakes for that at BRAKE_T from up to INSIDE_LOOK_M ahead
        if (offset != 0.0) {
            double v_in = 1e9;
            for (double x = 0.0; x <= INSIDE_LOOK_M; x += 5.0) {
                double k = at(line.kappa, sp + x);
                if (offset * k <= 0.0) continue;
                double vc = at(line.v, sp + x) * scale * inside_factor(offset, k);
                v_in = std::min(v_in, sqrt(vc * vc + 2.0 * brake_at(vc) * x));
            }
            if (v_in < v_ref) {
                v_ref = v_in;
                a_ff = std::min(a_ff, 0.0);
            }
        }
        v_ref_log = v_ref;
        double u = K_V * (v_ref - v) + a_ff / A_NORM + speed_int;
        // the integral holds the plan's speed where drag and cornering take pedal that the
        // feed-forward does not give; it stops while the pedal is beyond its range (anti-windup)
        if ((u < 1.0 || v_ref < v) && (u > -1.0 || v_ref > v) && v > 5.0)
            speed_int = std::max(-I_MAX, std::min(I_MAX, speed_int + K_I * (v_ref - v) *
                                                                 s->deltaTime));
        // the throttle at which simuv2's engine neither drives nor brakes: off the throttle the
        // engine would brake the driven wheels alone (a rear-drive car steps out mid-corner), so
        // the brakes, with their front/rear balance, do all the slowing
        double kb = eng_brake * (car->_enginerpm - tickover) / std::max(1.0, revs_max - tickover);
        double neutral = kb > 0 ? kb / (1.0 + kb) : 0.0;
        double ay_plan = v_ref * v_ref * fabs(at(line.kappa, sp));
        if (FULL_AY > 0.0 && v < v_ref && a_ff >= 0.0 && ay_plan < FULL_AY) u = 1.0;
        double throttle = neutral, brake = 0.0;
        if (u >= 0) throttle = std::max(neutral, std::min(1.0, u)); else brake = std::min(1.0, -u);
        // ABS: ease the brake when a wheel turns much slower than the car moves
        if (brake > 0 && v > 3.0) {
            double slip = 0.0;
            for (int i = 0; i < 4; i++) slip = std::max(slip, v - car->_wheelSpinVel(i) *
                                                         car->_wheelRadius(i));
            if (slip > 2.0) brake *= 0.6;
        }
        // traction control in slip space: simuv2 splits a tyre's force between the directions in
        // proportion to its longitudinal and side slips, so a driven wheel's spin takes side force
        // away; its longitudinal slip is kept inside TC_FRAC of the friction circle left by its
        // side slip
        tc_sx = tc_sy = 0.0;
        if (throttle > neutral && v > 3.0) {
            double excess = -1.0;
            for (int i = 0; i < 4; i++) {
                if (!driven[i]) continue;
                double sx = -car->_wheelSlipAccel(i) / v, sy = fabs(car->_wheelSlipSide(i)) / v;
                double room = TC_FRAC * sqrt(std::max(slip_peak * slip_peak - sy * sy,
                                                      0.0625 * slip_peak * slip_peak));
                excess = std::max(excess, sx - room);
                tc_sx = std::max(tc_sx, sx);
                tc_sy = std::max(tc_sy, sy);
            }
            if (excess > 0.0)
                throttle = neutral + (throttle - neutral) * std::max(0.0, 1.0 - excess / TC_RANGE);
        }
        // steering: curvature feed-forward plus lookahead feedback on the course
        double ks = at(line.kappa, sc + v * T_STEER);
        // running wide of the line in a curve (understeer on the way out): lift
        double wide = ks > 0.002 ? -lat : (ks < -0.002 ? lat : 0.0);
        if (wide > OUT0 && throttle > neutral && v > LIFT_V)
            throttle = neutral + (throttle - neutral) * std::max(0.0, 1.0 - (wide - OUT0) / OUT_RANGE);
        double h0 = line.heading[seg], h1 = line.heading[(seg + 1) % line.x.size()];
        double f = (sc - line.s[seg]) / (line.s[seg + 1] - line.s[seg]);
        double hd = h0 + f * wrap(h1 - h0);
        double course = v > 5.0 ? atan2(vy_g, vx_g) : car->_yaw;
        double dpsi = wrap(course - hd);
        // the feedback saturates: far from the line (the grid, after a slide) the car merges back
        // at a bounded angle instead of swerving at full lock
        double lat_c = std::max(-LAT_CAP, std::min(LAT_CAP, lat));
        double fb = K_P * (lat_c + X_LA * dpsi);
        fb = std::max(-FB_CAP, std::min(FB_CAP, fb));
        // yaw-rate feedback: a car turning faster than its path (oversteer) is steered out
        double yaw_err = car->_yaw_rate - v * ks;
        double slip_ff = std::max(-SLIP_CAP, std::min(SLIP_CAP, K_AY * v * v * ks));
        double delta = atan(wheelbase * ks) + slip_ff - fb - K_R * yaw_err;
        // the front tyres' slip angle (the steering against the direction the front axle moves)
        // kept within FRONT_SLIP of their peak's: beyond the peak of simuv2's magic formula more
        // steering takes side force away and scrubs speed (the feedback would wind it to full lock)
        if (FRONT_SLIP > 0.0 && car->_speed_x > FRONT_SLIP_V) {
            double beta_f = atan2(car->_speed_y + front_arm * car->_yaw_rate, car->_speed_x);
            double a_max = FRONT_SLIP * asin(std::min(front_slip_peak, 1.0));
            delta = std::max(beta_f - a_max, std::min(beta_f + a_max, delta));
        }
        // airborne (a crest, a jump): wheels along the car's course, no drive, no brakes, so that
        // it lands straight
        double clearance = car->_pos_Z - RtTrackHeightL(&car->_trkPos);
        if (ride0 < 0.0) ride0 = clearance;  // the first call: at rest on the grid
        air = clearance - ride0;
        if (air > AIR_M) {
            delta = wrap(course - car->_yaw);
            throttle = neutral;
            brake = 0.0;
            landed_at = s->currentTime;
        } else if (s->currentTime - landed_at < LANDING_S) {
            // just landed: back onto the line gently (a full correction at once spins the car)
            delta = atan(wheelbase * ks) - LANDING_GAIN * fb;
        }
        double steer = delta / car->_steerLock;
        car->_steerCmd = (tdble)std::max(-1.0, std::min(1.0, steer));
        car->_accelCmd = (tdble)throttle;
        car->_brakeCmd = (tdble)brake;
        car->_gearCmd = shift(car);
        // in a race with others, a car stuck (off the track after a knock, against a wall or a
        // car) backs out: STUCK_S below 1 m/s away from its line or across it, then up to
        // REVERSE_S in reverse, steering its nose towards the line's heading
        if (s->_ncars > 1 && s->currentTime > 3.0) {
            bool off_line = fabs(lat) > 2.0 || fabs(wrap(car->_yaw - hd)) > 0.6;
            if (s->currentTime < reverse_until) {
                double turn = wrap(hd - car->_yaw);
                car->_gearCmd = -1;
                car->_steerCmd = (tdble)(turn > 0.0 ? -1.0 : 1.0);
                car->_accelCmd = 0.5;
                car->_brakeCmd = 0.0;
                if (fabs(turn) < 0.3 && fabs(lat) < 2.0) reverse_until = -1.0;
            } else if (v < 1.0 && off_line) {
                stuck_time += s->deltaTime;
                if (stuck_time > STUCK_S) {
                    reverse_until = s->currentTime + REVERSE_S;
                    stuck_time = 0.0;
                }
            } else {
                stuck_time = 0.0;
            }
        }
        // the clutch slips for the start only
        if (car->_gear <= 1 && v < 15.0) {
            clutch_time += s->deltaTime;
            car->_clutchCmd = (tdble)std::max(0.0, 0.7 - clutch_time);
        } else {
            car->_clutchCmd = 0.0;
        }
        // the footprint: each corner of the car against the main track's edges
        for (int i = 0; i < 4; i++) {
            tTrkLocPos p;
            RtTrackGlobal2Local(car->_trkPos.seg, car->_corner_x(i), car->_corner_y(i), &p,
                                TR_LPOS_MAIN);
            edge_min = std::min(edge_min, (double)std::min(p.toLeft, p.toRight));
            edge_win = std::min(edge_win, (double)std::min(p.toLeft, p.toRight));
        }
        if (logf) {
            bool lap_done = car->_laps != last_laps;
            bool lead_lap = s->cars[0]->_laps != last_lead_laps;  // the leader's line: who led
            last_lead_laps = s->cars[0]->_laps;
            if (lap_done || lead_lap || s->currentTime - last_log >= 0.1) {
                last_log = s->currentTime;
                last_laps = car->_laps;
                fprintf(logf, "%.3f,%d,%.2f,%.3f,%.3f,%.4f,%.3f,%.3f,%.3f,%d,%.0f,%.3f,%.3f,%.3f,"
                        "%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%d,%.3f,%.3f,%.3f,%.3f,%.3f,%d,%.3f,"
                        "%.3f,%d,%d,%d,%.2f,%.2f,%d,%.2f\n",
                        s->currentTime, car->_laps,
                        car->_distFromStartLine, car->_pos_X, car->_pos_Y, car->_yaw, v,
                        car->_accel_x, car->_accel_y, car->_gear,
                        car->_enginerpm * 30.0 / M_PI, throttle, brake, car->_steerCmd, lat,
                        car->_trkPos.toMiddle, car->_trkPos.toLeft, car->_trkPos.toRight,
                        edge_win, edge_min, air, car->_dammage, car->_lastLapTime,
                        car->_bestLapTime, tc_sx, tc_sy, v_ref_log, car->_pos, offset,
                        gap_ahead, contacts, s->cars[0]->index, s->cars[0]->_laps,
                        std::min(near_gap, 999.0), near_lat, pass_car,
                        std::min(cap_log, 999.0));
                edge_win = 1e9;
                if (lap_done) fflush(logf);
            }
        }
    }

    void endRace(int index, tCarElt *car, tSituation *s) {
        if (logf) { fclose(logf); logf = nullptr; }
    }

    void shutdownRobot(int index) {
        if (logf) { fclose(logf); logf = nullptr; }
    }
};

Bot *bots[MAX_BOTS + 1] = {nullptr};

Bot &bot(int index) {
    if (index < 1 || index > MAX_BOTS) index = 1;
    if (!bots[index]) bots[index] = new Bot(index);
    return *bots[index];
}

void close_all_logs() {
    for (Bot *b : bots)
        if (b && b->logf) { fclose(b->logf); b->logf = nullptr; }
}

void rbInitTrack(int index, tTrack *track, void *carHandle, void **carParmHandle,
                 tSituation *s) {
    bot(index).initTrack(index, track, carHandle, carParmHandle, s);
}
void rbNewRace(int index, tCarElt *car, tSituation *s) { bot(index).newRace(index, car, s); }
void rbDrive(int index, tCarElt *car, tSituation *s) { bot(index).drive(index, car, s); }
void rbEndRace(int index, tCarElt *car, tSituation *s) { bot(index).endRace(index, car, s); }
void rbShutdown(int index) { bot(index).shutdownRobot(index); }

int initFuncPt(int index, void *pt) {
    tRobotItf *itf = (tRobotItf *)pt;
    itf->rbNewTrack = rbInitTrack;
    itf->rbNewRace = rbNewRace;
    itf->rbDrive = rbDrive;
    itf->rbPitCmd = nullptr;
    itf->rbEndRace = rbEndRace;
    itf->rbShutdown = rbShutdown;
    itf->index = index;
    return 0;
}

}  // namespace

extern "C" int racingline(tModInfo *modInfo) {
    memset(modInfo, 0, MAX_BOTS * sizeof(tModInfo));
    for (int i = 0; i < MAX_BOTS; i++) {
        std::string name = i == 0 ? "racingline" : "racingline " + std::to_string(i + 1);
        modInfo[i].name = strdup(name.c_str());
        modInfo[i].desc = strdup("racingline: follows the line racingline optimized for the car");
        modInfo[i].fctInit = initFuncPt;
        modInfo[i].gfId = ROB_IDENT;
        modInfo[i].index = i + 1;
    }
    return 0;
}
