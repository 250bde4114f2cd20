/* endless-fw command line (firmware/port/linux/args.h): defaults, every option, and one error
 * line naming the option for every kind of bad value. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "args.h"

#define ARGV(...) ((char *const[]){"endless-fw", __VA_ARGS__, NULL})
#define ARGC(...) ((int)(sizeof((char *const[]){"endless-fw", __VA_ARGS__}) / sizeof(char *)))
#define PARSE(out, msg, ...)                                                                       \
    endless_fwargs_parse(ARGC(__VA_ARGS__), ARGV(__VA_ARGS__), (out), (msg), sizeof(msg))

static void test_defaults(void **state)
{
    (void)state;
    endless_fwargs_t a;
    char msg[256];
    assert_int_equal(PARSE(&a, msg, "--image", "z12.img", "--can", "vcan0,vcan1,vcan2"),
                     ENDLESS_OK);
    assert_string_equal(msg, "");
    assert_string_equal(a.image_path, "z12.img");
    assert_int_equal(a.n_can, 3);
    assert_string_equal(a.can[0], "vcan0");
    assert_string_equal(a.can[1], "vcan1");
    assert_string_equal(a.can[2], "vcan2");
    assert_int_equal(a.traj, ENDLESS_FWARGS_TRAJ_TURN);
    assert_true(a.traj_position_m[0] == 0.0 && a.traj_position_m[1] == 0.0 &&
                a.traj_position_m[2] == 1.5);
    assert_true(a.traj_duration_s == ENDLESS_FWARGS_DEFAULT_TURN_S);
    assert_true(a.traj_turns == 1.0);
    assert_true(a.rate_hz == 0.0);
    assert_null(a.lcm_url);
    assert_int_equal(a.lcm_off, 0);
    assert_null(a.channel);
    assert_int_equal(a.decimation, ENDLESS_FWARGS_DEFAULT_DECIMATION);
    assert_int_equal(a.rt_prio, ENDLESS_FWARGS_DEFAULT_RT_PRIO);
    assert_int_equal(a.rt_prio, 80); /* above PREEMPT_RT's IRQ threads (50) */
    assert_true(a.rt_prio_thread[1] == 0 && a.rt_prio_thread[2] == 0);
    assert_true(a.cpu[0] == -1 && a.cpu[1] == -1 && a.cpu[2] == -1);
    assert_int_equal(a.allow_non_rt, 0);
    assert_true(a.duration_s == 0.0);
    assert_int_equal(a.quiet, 0);
    assert_int_equal(a.hold_on_fault, 0);
    assert_int_equal(a.max_overruns, 0);
    assert_int_equal(a.master_node, 0);
    assert_int_equal(a.help, 0);
}

static void test_all_options(void **state)
{
    (void)state;
    endless_fwargs_t a;
    char msg[256];
    assert_int_equal(PARSE(&a, msg, "--image=r.img", "--can", "can0", "--trajectory",
                           "turn:0.1,-0.2,1.25,30,-2", "--rate", "500", "--lcm", "memq://",
                           "--channel", "ROBOT_A", "--decimation=5", "--rt", "0", "--duration",
                           "12.5", "--quiet", "--hold-on-fault", "--max-overruns", "20",
                           "--allow-non-rt", "--cpu", "1,-,0", "--master-node", "100"),
                     ENDLESS_OK);
    assert_string_equal(a.image_path, "r.img");
    assert_int_equal(a.n_can, 1);
    assert_true(a.traj_position_m[0] == 0.1 && a.traj_position_m[1] == -0.2 &&
                a.traj_position_m[2] == 1.25);
    assert_true(a.traj_duration_s == 30.0 && a.traj_turns == -2.0);
    assert_true(a.rate_hz == 500.0);
    assert_string_equal(a.lcm_url, "memq://");
    assert_string_equal(a.channel, "ROBOT_A");
    assert_int_equal(a.decimation, 5);
    assert_int_equal(a.rt_prio, 0);
    assert_true(a.duration_s == 12.5);
    assert_int_equal(a.quiet, 1);
    assert_int_equal(a.hold_on_fault, 1);
    assert_int_equal(a.max_overruns, 20);
    assert_int_equal(a.master_node, 100);
    assert_int_equal(a.allow_non_rt, 1);
    assert_true(a.cpu[0] == 1 && a.cpu[1] == -1 && a.cpu[2] == 0);
    /* priorities of the three threads (issue 16, finding 13) */
    assert_int_equal(PARSE(&a, msg, "--image", "x", "--can", "c", "--rt", "90,20,10"), ENDLESS_OK);
    assert_true(a.rt_prio == 90 && a.rt_prio_thread[0] == 90 && a.rt_prio_thread[1] == 20 &&
                a.rt_prio_thread[2] == 10);
    assert_int_equal(a.allow_non_rt, 0);
    assert_true(a.cpu[0] == -1 && a.cpu[1] == -1 && a.cpu[2] == -1);
    assert_int_equal(PARSE(&a, msg, "--image", "x", "--can", "c", "--rt", "70,-,5"), ENDLESS_OK);
    assert_true(a.rt_prio == 70 && a.rt_prio_thread[1] == 0 && a.rt_prio_thread[2] == 5);
}

static void test_trajectories(void **state)
{
    (void)state;
    endless_fwargs_t a;
    char msg[256];
    assert_int_equal(PARSE(&a, msg, "--image", "x", "--can", "c", "--trajectory", "turn:1,2,3"),
                     ENDLESS_OK);
    assert_int_equal(a.traj, ENDLESS_FWARGS_TRAJ_TURN);
    assert_true(a.traj_position_m[2] == 3.0 && a.traj_duration_s == ENDLESS_FWARGS_DEFAULT_TURN_S &&
                a.traj_turns == 1.0);
    assert_int_equal(PARSE(&a, msg, "--image", "x", "--can", "c", "--trajectory", "turn:1,2,3,7"),
                     ENDLESS_OK);
    assert_true(a.traj_duration_s == 7.0 && a.traj_turns == 1.0);
    assert_int_equal(PARSE(&a, msg, "--image", "x", "--can", "c", "--trajectory", "hold"),
                     ENDLESS_OK);
    assert_int_equal(a.traj, ENDLESS_FWARGS_TRAJ_HOLD);
    assert_true(a.traj_position_m[2] == 1.5 && a.traj_duration_s == ENDLESS_FWARGS_DEFAULT_HOLD_S);
    assert_int_equal(PARSE(&a, msg, "--image", "x", "--can", "c", "--trajectory", "hold:0,0,2,3.5"),
                     ENDLESS_OK);
    assert_true(a.traj_position_m[2] == 2.0 && a.traj_duration_s == 3.5);
    assert_int_equal(
        PARSE(&a, msg, "--image", "x", "--can", "c", "--trajectory", "path/to/turns.csv"),
        ENDLESS_OK);
    assert_int_equal(a.traj, ENDLESS_FWARGS_TRAJ_FILE);
    assert_string_equal(a.traj_path, "path/to/turns.csv");
    /* a name that only starts like a built-in is a file */
    assert_int_equal(PARSE(&a, msg, "--image", "x", "--can", "c", "--trajectory", "turnaround.csv"),
                     ENDLESS_OK);
    assert_int_equal(a.traj, ENDLESS_FWARGS_TRAJ_FILE);
    assert_int_equal(PARSE(&a, msg, "--image", "x", "--can", "c", "--lcm", "off"), ENDLESS_OK);
    assert_int_equal(a.lcm_off, 1);
    assert_null(a.lcm_url);
}

/* Each bad command line: ENDLESS_E_ARG and a message containing `want`. */
typedef struct {
    int argc;
    char *const *argv;
    const char *want;
} bad_case_t;

#define BAD(want, ...)                                                                             \
    {                                                                                              \
        ARGC(__VA_ARGS__), ARGV(__VA_ARGS__), want                                                 \
    }

static void test_bad(void **state)
{
    (void)state;
    const bad_case_t cases[] = {
        BAD("--image is required", "--can", "vcan0"),
        BAD("--can is required", "--image", "x"),
        BAD("--image needs a value", "--can", "c", "--image"),
        BAD("unknown option '--speed'", "--image", "x", "--can", "c", "--speed", "3"),
        BAD("unexpected argument 'extra'", "--image", "x", "--can", "c", "extra"),
        BAD("--image given twice", "--image", "x", "--image", "y", "--can", "c"),
        BAD("--can: empty interface name", "--image", "x", "--can", "vcan0,,vcan1"),
        BAD("--can: interface 'vcan0' given twice", "--image", "x", "--can", "vcan0,vcan0"),
        BAD("longer than 15", "--image", "x", "--can", "averyveryverylongname"),
        BAD("--can: more than 8", "--image", "x", "--can", "a,b,c,d,e,f,g,h,i"),
        BAD("--rate: 'fast' is not a finite number", "--image", "x", "--can", "c", "--rate",
            "fast"),
        BAD("--rate: 'nan' is not a finite number", "--image", "x", "--can", "c", "--rate", "nan"),
        BAD("--rate: -5 Hz is not in", "--image", "x", "--can", "c", "--rate", "-5"),
        BAD("--rate: 1e9 Hz is not in", "--image", "x", "--can", "c", "--rate", "1e9"),
        BAD("--rate: '100Hz'", "--image", "x", "--can", "c", "--rate", "100Hz"),
        BAD("--decimation: 0 is not in", "--image", "x", "--can", "c", "--decimation", "0"),
        BAD("--decimation: '2.5' is not an integer", "--image", "x", "--can", "c", "--decimation",
            "2.5"),
        BAD("--rt: the loop's 100 is not in 0..99", "--image", "x", "--can", "c", "--rt", "100"),
        BAD("--rt 0 (normal scheduling) needs --allow-non-rt", "--image", "x", "--can", "c", "--rt",
            "0"),
        BAD("--rt: the publisher's priority 80 is not below the loop's 80", "--image", "x", "--can",
            "c", "--rt", "80,80"),
        BAD("--rt: the logger's 'x' is not an integer", "--image", "x", "--can", "c", "--rt",
            "80,1,x"),
        BAD("--rt: empty value for the loop", "--image", "x", "--can", "c", "--rt", "-,1"),
        BAD("--rt: more than three values", "--image", "x", "--can", "c", "--rt", "9,1,1,1"),
        BAD("--cpu: the publisher's 1024 is not in 0..1023", "--image", "x", "--can", "c", "--cpu",
            "0,1024"),
        BAD("--cpu given twice", "--image", "x", "--can", "c", "--cpu", "0", "--cpu", "1"),
        BAD("--max-overruns: 33 is not in 1..32", "--image", "x", "--can", "c", "--max-overruns",
            "33"),
        /* the value as given, sign included (issue 18: -0 was shown as 0) */
        BAD("--max-overruns: -0 is not in 1..32", "--image", "x", "--can", "c", "--max-overruns",
            "-0"),
        BAD("--decimation: -0 is not in", "--image", "x", "--can", "c", "--decimation", "-0"),
        BAD("--max-overruns: 'many'", "--image", "x", "--can", "c", "--max-overruns", "many"),
        BAD("--master-node: 128 is not a node id in 1..127", "--image", "x", "--can", "c",
            "--master-node", "128"),
        BAD("--master-node: 0 is not a node id in 1..127", "--image", "x", "--can", "c",
            "--master-node", "0"),
        BAD("--duration: 0 s is not in", "--image", "x", "--can", "c", "--duration", "0"),
        BAD("--duration: 'inf'", "--image", "x", "--can", "c", "--duration", "inf"),
        BAD("--lcm: 'localhost' is not a URL", "--image", "x", "--can", "c", "--lcm", "localhost"),
        BAD("--channel: ' ' in 'A B'", "--image", "x", "--can", "c", "--channel", "A B"),
        BAD("--trajectory: turn needs X,Y,Z", "--image", "x", "--can", "c", "--trajectory",
            "turn:1,2"),
        BAD("--trajectory: field 2 of 'turn:1,y,3'", "--image", "x", "--can", "c", "--trajectory",
            "turn:1,y,3"),
        BAD("--trajectory: field 3 of 'turn:1,2,'", "--image", "x", "--can", "c", "--trajectory",
            "turn:1,2,"),
        BAD("--trajectory: duration -1 s", "--image", "x", "--can", "c", "--trajectory",
            "turn:0,0,1,-1"),
        BAD("--trajectory: turns 0", "--image", "x", "--can", "c", "--trajectory",
            "turn:0,0,1,10,0"),
        BAD("--trajectory: turns 5000", "--image", "x", "--can", "c", "--trajectory",
            "turn:0,0,1,10,5000"),
        BAD("--trajectory: turn takes at most 5", "--image", "x", "--can", "c", "--trajectory",
            "turn:0,0,1,10,1,2"),
        BAD("--trajectory: hold takes at most 4", "--image", "x", "--can", "c", "--trajectory",
            "hold:0,0,1,10,1"),
        BAD("--trajectory: field 1 of 'hold:nan,0,1'", "--image", "x", "--can", "c", "--trajectory",
            "hold:nan,0,1"),
        BAD("--trajectory: empty value", "--image", "x", "--can", "c", "--trajectory", ""),
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
        endless_fwargs_t a;
        char msg[256];
        endless_status_t st =
            endless_fwargs_parse(cases[i].argc, cases[i].argv, &a, msg, sizeof msg);
        if (st != ENDLESS_E_ARG || strstr(msg, cases[i].want) == NULL ||
            strchr(msg, '\n') != NULL) {
            print_error("case %zu: status %d, message '%s', wanted '%s'\n", i, (int)st, msg,
                        cases[i].want);
            fail();
        }
    }
}

static void test_help_and_truncation(void **state)
{
    (void)state;
    endless_fwargs_t a;
    char msg[256];
    /* --help wins over everything else, even bad options */
    assert_int_equal(PARSE(&a, msg, "--rate", "x", "--help"), ENDLESS_OK);
    assert_int_equal(a.help, 1);
    assert_non_null(strstr(endless_fwargs_usage(), "exit codes"));
    /* a tiny message buffer is still NUL-terminated */
    char small[8];
    memset(small, 'x', sizeof small);
    assert_int_equal(endless_fwargs_parse(ARGC("--bogus-option"), ARGV("--bogus-option"), &a, small,
                                          sizeof small),
                     ENDLESS_E_ARG);
    assert_int_equal(small[sizeof small - 1], '\0');
    assert_int_equal(endless_fwargs_parse(1, ARGV("--x"), NULL, msg, sizeof msg), ENDLESS_E_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_defaults),
        cmocka_unit_test(test_all_options),
        cmocka_unit_test(test_trajectories),
        cmocka_unit_test(test_bad),
        cmocka_unit_test(test_help_and_truncation),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
