// The monitor library (host/lib/src/lcm/, lcmlog.cpp): LCM log reading and writing, the
// check spec, the known sequence over memq:// with a deliberate gap, a malformed message,
// a late and an out-of-order one, the CSV written and read back, and the plots.
#include <cstdio>
#include <filesystem>
#include <lcm/lcm-cpp.hpp>
#include <string>
#include <sys/time.h>
#include <vector>

#include "check.hpp"
#include "endless/host/error.hpp"
#include "endless/host/lcmlog.hpp"
#include "endless/host/monitor.hpp"
#include "sequence.hpp"

using namespace endless;
using endless::test::encode;
using endless::test::sequence_message;
using endless::test::SequenceSpec;

namespace
{

int64_t now_utime()
{
    struct timeval tv;
    gettimeofday(&tv, nullptr);
    return static_cast<int64_t>(tv.tv_sec) * 1000000 + tv.tv_usec;
}

std::vector<std::string> lines_of(const std::string &text)
{
    std::vector<std::string> out;
    size_t start = 0;
    while (start < text.size()) {
        size_t nl = text.find('\n', start);
        if (nl == std::string::npos) {
            nl = text.size();
        }
        out.push_back(text.substr(start, nl - start));
        start = nl + 1;
    }
    return out;
}

std::string field(const std::string &header, const std::string &row, const std::string &name)
{
    auto split = [](const std::string &s) {
        std::vector<std::string> v;
        size_t a = 0;
        while (true) {
            size_t c = s.find(',', a);
            v.push_back(s.substr(a, c == std::string::npos ? std::string::npos : c - a));
            if (c == std::string::npos) {
                return v;
            }
            a = c + 1;
        }
    };
    const auto h = split(header), r = split(row);
    for (size_t i = 0; i < h.size() && i < r.size(); i++) {
        if (h[i] == name) {
            return r[i];
        }
    }
    return "<no column " + name + ">";
}

void test_log_round_trip()
{
    const std::string dir = endless::test::temp_dir("lcmlog");
    const std::string path = dir + "/a.lcm";
    {
        LcmLogWriter w(path);
        w.write(1234567, "CH_A", "abc", 3);
        w.write(-5, "ENDLESS_TELEMETRY", "", 0);
        w.write(99, "X", "\x00\x01\x02\xff", 4);
        w.close();
    }
    CHECK(is_lcm_log(path));
    LcmLogReader r(path);
    LcmLogEvent e;
    CHECK(r.next(e) && e.number == 0 && e.utime == 1234567 && e.channel == "CH_A" &&
          e.data.size() == 3 && e.data[2] == 'c');
    CHECK(r.next(e) && e.number == 1 && e.utime == -5 && e.channel == "ENDLESS_TELEMETRY" &&
          e.data.empty());
    CHECK(r.next(e) && e.number == 2 && e.data.size() == 4 && e.data[3] == 0xff);
    CHECK(!r.next(e));

    // the exact bytes of one event (big-endian header)
    const std::string bytes = endless::test::slurp(path);
    CHECK(bytes.size() == (28 + 4 + 3) + (28 + 17) + (28 + 1 + 4));
    CHECK(static_cast<unsigned char>(bytes[0]) == 0xED &&
          static_cast<unsigned char>(bytes[3]) == 0x01);
    CHECK(static_cast<unsigned char>(bytes[19]) == 0x87 && bytes[23] == 4 &&
          bytes[27] == 3); // 1234567 = 0x12D687

    // truncated in the data of the last event
    std::FILE *f = std::fopen((dir + "/t.lcm").c_str(), "wb");
    std::fwrite(bytes.data(), 1, bytes.size() - 2, f);
    std::fclose(f);
    LcmLogReader rt(dir + "/t.lcm");
    CHECK(rt.next(e) && rt.next(e));
    CHECK_THROWS(InputError, rt.next(e),
                 "t.lcm: event at byte 80: truncated: channel and data need 5 bytes, 3 left");

    // bad sync word of the second event
    std::string bad = bytes;
    bad[35] = 0;
    f = std::fopen((dir + "/s.lcm").c_str(), "wb");
    std::fwrite(bad.data(), 1, bad.size(), f);
    std::fclose(f);
    LcmLogReader rs(dir + "/s.lcm");
    CHECK(rs.next(e));
    CHECK_THROWS(InputError, rs.next(e), "s.lcm: event at byte 35: bad sync word");

    f = std::fopen((dir + "/n.lcm").c_str(), "wb");
    std::fputs("recv_utime,utime\n", f);
    std::fclose(f);
    CHECK(!is_lcm_log(dir + "/n.lcm"));
    CHECK_THROWS(InputError, LcmLogReader(dir + "/n.lcm"), "n.lcm: not an LCM log");
    CHECK_THROWS(InputError, LcmLogReader(dir + "/missing.lcm"), "missing.lcm: cannot open");
    std::filesystem::remove_all(dir);
}

void test_check_spec()
{
    const CheckSpec s =
        parse_check_spec("rate=100,min-fraction=0.9,duration=2.5,late-ms=250,max-missing=3,wait=4");
    CHECK(s.rate_hz == 100 && s.min_fraction == 0.9 && s.duration_s == 2.5 && s.late_ms == 250 &&
          s.max_missing == 3 && s.wait_s == 4);
    const CheckSpec d = parse_check_spec("duration=1,rate=50");
    CHECK(d.min_fraction == 0.95 && d.late_ms == 100 && d.max_missing == 0);
    CHECK_THROWS(InputError, parse_check_spec("rate=100"), "rate=HZ and duration=S are required");
    CHECK_THROWS(InputError, parse_check_spec("rate=-1,duration=1"),
                 "rate: expected a rate > 0 Hz");
    CHECK_THROWS(InputError, parse_check_spec("rate=1,duration=1,min-fraction=1.5"),
                 "min-fraction: expected a value in (0, 1]");
    CHECK_THROWS(InputError, parse_check_spec("rate=1,duration=nan"),
                 "duration: expected a number, found 'nan'");
    CHECK_THROWS(InputError, parse_check_spec("rate=1,duration=1,speed=3"), "unknown key 'speed'");
    CHECK_THROWS(InputError, parse_check_spec("rate=1,duration"), "'duration': expected KEY=VALUE");
    CHECK_THROWS(InputError, parse_check_spec("rate=1,duration=1,max-missing=1.5"),
                 "max-missing: expected an integer");
    CHECK(channels_for_prefix("HIL").telemetry == "HIL_TELEMETRY" &&
          channels_for_prefix("HIL").event == "HIL_EVENT");
    CHECK(channels_for_prefix("ENDLESS").telemetry == Channels{}.telemetry);
    CHECK_THROWS(InputError, channels_for_prefix(""), "--channel: expected a non-empty prefix");
    CHECK_THROWS(InputError, channels_for_prefix("a b"), "--channel: 'a b'");
}

void test_validation()
{
    const SequenceSpec s;
    telemetry_t t = sequence_message(s, 5), out;
    CHECK(decode_telemetry(encode(t).data(), encode(t).size(), out).empty() && out.cycle == 50);
    const auto m = endless::test::malformed_bytes(s);
    CHECK(decode_telemetry(m.data(), m.size(), out).find("cannot decode") == 0);
    event_t e = endless::test::sequence_event(s, 1, "x");
    CHECK(
        decode_telemetry(encode(e).data(), encode(e).size(), out).find("wrong type fingerprint") !=
        std::string::npos);
    t.force_n[11] = std::nanf("");
    CHECK(decode_telemetry(encode(t).data(), encode(t).size(), out) ==
          "a non-finite value (NaN or infinity) in cycle 50");
    t = sequence_message(s, 5);
    t.force_n[12] = std::nanf(""); // beyond n_cables: not meaningful, not checked
    CHECK(decode_telemetry(encode(t).data(), encode(t).size(), out).empty());
    t.n_cables = 17;
    CHECK(decode_telemetry(encode(t).data(), encode(t).size(), out) == "n_cables 17 outside 1..16");
    t = sequence_message(s, 5);
    t.decimation = 0;
    CHECK(decode_telemetry(encode(t).data(), encode(t).size(), out) == "decimation 0 < 1");
}

// The acceptance sequence, in-process over memq://: 100 messages at 100 Hz (decimation
// 10); messages 40..42 never sent (one gap, 3 missing); a truncated message after 60; an
// event after 70; message 80 sent again after 81 (out of order); message 90 with a utime
// 0.5 s old (late).
void test_memq_sequence()
{
    const std::string dir = endless::test::temp_dir("monitor");
    SequenceSpec s;
    s.utime0 = now_utime();
    lcm::LCM lcm("memq://");
    CHECK(lcm.good());
    Monitor mon(Channels{}, 100);
    subscribe_monitor(lcm, mon);
    mon.open_csv(dir + "/run.csv", dir + "/run-events.csv");
    std::vector<telemetry_t> sent;
    auto pub = [&](const std::string &ch, const std::vector<uint8_t> &b) {
        CHECK(lcm.publish(ch, b.data(), static_cast<unsigned>(b.size())) == 0);
        while (lcm.handleTimeout(0) > 0) {
        }
    };
    for (int64_t k = 0; k < 100; k++) {
        telemetry_t t = sequence_message(s, k);
        t.utime = now_utime() - 1000; // sent "1 ms ago": within late-ms
        if (k == 90) {
            t.utime -= 500000;
        }
        if (k < 40 || k > 42) {
            pub("ENDLESS_TELEMETRY", encode(t));
            sent.push_back(t);
        }
        if (k == 60) {
            pub("ENDLESS_TELEMETRY", endless::test::malformed_bytes(s));
        }
        if (k == 70) {
            pub("ENDLESS_EVENT", encode(endless::test::sequence_event(s, k, "force, \"quoted\"")));
        }
        if (k == 81) {
            pub("ENDLESS_TELEMETRY", encode(sequence_message(s, 80)));
        }
        pub("OTHER_CHANNEL", encode(t)); // not ours: ignored
    }
    mon.close_csv();
    const MonitorCounts &c = mon.counts();
    CHECK_MSG(c.telemetry == 97, "telemetry " + std::to_string(c.telemetry));
    CHECK(c.missing == 3 && c.gaps == 1);
    CHECK(c.malformed == 1);
    CHECK(c.late == 1);
    CHECK(c.out_of_order == 1);
    CHECK(c.events == 1 && mon.recent_events().size() == 1 && mon.recent_events().back().code == 7);
    CHECK(mon.last() && mon.last()->cycle == 990);
    CHECK(mon.problems().size() == 4);
    if (mon.problems().size() == 4) {
        CHECK_MSG(mon.problems()[0] ==
                      "cycle 430: 3 message(s) missing (cycle 390 -> 430, decimation 10)",
                  mon.problems()[0]);
        CHECK_MSG(mon.problems()[1].find("malformed telemetry after cycle 600: cannot decode") == 0,
                  mon.problems()[1]);
        CHECK_MSG(mon.problems()[2] ==
                      "cycle 800 received after cycle 810 (duplicate or out of order)",
                  mon.problems()[2]);
        CHECK_MSG(mon.problems()[3].find("cycle 900: late, received 50") == 0, mon.problems()[3]);
    }
    CheckSpec spec = parse_check_spec("rate=100,duration=1");
    CheckResult r = mon.check(spec);
    CHECK(!r.pass);
    CHECK_MSG(
        r.line.find("check FAIL (missing, malformed, late, out of order): 97 telemetry messages") ==
            0,
        r.line);
    CHECK_MSG(r.line.find("missing 3 in 1 gap(s) (allowed 0), malformed 1, late 1 (> 100 ms") !=
                  std::string::npos,
              r.line);

    // CSV: one row per well-formed, in-order message, the gap on the row after it
    const auto rows = lines_of(endless::test::slurp(dir + "/run.csv"));
    CHECK(rows.size() == 98);
    CHECK(rows.size() > 0 &&
          rows[0].rfind("recv_utime,utime,cycle,decimation,state,n_cables,", 0) == 0);
    CHECK(rows.size() > 0 && rows[0].find(",force_n_12,") != std::string::npos &&
          rows[0].find("force_n_13") == std::string::npos);
    int64_t missing_total = 0, late_total = 0;
    for (size_t i = 1; i < rows.size(); i++) {
        missing_total += std::stoll(field(rows[0], rows[i], "missing_before"));
        late_total += std::stoll(field(rows[0], rows[i], "late"));
    }
    CHECK(missing_total == 3 && late_total == 1);
    CHECK(rows.size() > 41 && field(rows[0], rows[41], "cycle") == "430" &&
          field(rows[0], rows[41], "missing_before") == "3");
    CHECK(rows.size() > 41 && field(rows[0], rows[40], "cycle") == "390" &&
          field(rows[0], rows[40], "missing_before") == "0");
    CHECK(rows.size() > 1 && field(rows[0], rows[1], "force_n_12") == [&] {
        char b[40];
        std::snprintf(b, sizeof b, "%.9g", static_cast<double>(sent[0].force_n[11]));
        return std::string(b);
    }());
    const auto ev = lines_of(endless::test::slurp(dir + "/run-events.csv"));
    CHECK(ev.size() == 2 &&
          ev[1].find(",700,7,1,4,3,1,4,101.5,100,\"force, \"\"quoted\"\"\"") != std::string::npos);

    // the CSV reads back as the same messages (compared as encoded bytes); the duplicate
    // 80 is not in it
    std::vector<telemetry_t> back = load_telemetry(dir + "/run.csv");
    std::vector<telemetry_t> expect;
    for (const auto &t : sent) {
        if (!(expect.size() > 0 && t.cycle <= expect.back().cycle)) {
            expect.push_back(t);
        }
    }
    CHECK(back.size() == expect.size());
    bool same = back.size() == expect.size();
    for (size_t i = 0; same && i < back.size(); i++) {
        same = encode(back[i]) == encode(expect[i]);
    }
    CHECK_MSG(same, "CSV round trip differs");

    // the live view shows the last state
    const std::string view = mon.live_view(now_utime());
    CHECK(view.find("cycle 990") != std::string::npos &&
          view.find("missing 3 in 1 gap(s)") != std::string::npos &&
          view.find("force, \"quoted\"") != std::string::npos);
    CHECK(lines_of(view).size() > 12);
    std::filesystem::remove_all(dir);
}

void test_window_and_pass()
{
    SequenceSpec s;
    Monitor mon;
    mon.set_window(2.0);
    for (int64_t k = 0; k < 300; k++) {
        const telemetry_t t = sequence_message(s, k);
        const auto b = encode(t);
        mon.handle(t.utime + 2000, "ENDLESS_TELEMETRY", b.data(), b.size());
    }
    CHECK(mon.done());
    CHECK_MSG(mon.counts().telemetry == 201, std::to_string(mon.counts().telemetry)); // 0 .. 2.00 s
    const CheckResult r = mon.check(parse_check_spec("rate=100,duration=2"));
    CHECK_MSG(r.pass &&
                  r.line.find("check PASS: 201 telemetry messages in 2.000 s (100.00 Hz") == 0,
              r.line);
    CHECK(!mon.check(parse_check_spec("rate=200,duration=2")).pass); // fraction 0.5
    Monitor late(Channels{}, 1.0);
    const auto b = encode(sequence_message(s, 0));
    late.handle(sequence_message(s, 0).utime + 2000, "ENDLESS_TELEMETRY", b.data(), b.size());
    CHECK(late.counts().late == 1);
    Monitor none;
    const CheckResult rn = none.check(parse_check_spec("rate=100,duration=2"));
    CHECK(!rn.pass && rn.line.find("check FAIL (no telemetry on ENDLESS_TELEMETRY)") == 0);
}

void test_log_and_plots()
{
    const std::string dir = endless::test::temp_dir("monplot");
    SequenceSpec s;
    {
        LcmLogWriter w(dir + "/run.lcm");
        for (int64_t k = 0; k < 500; k++) {
            const auto b = encode(sequence_message(s, k));
            w.write(sequence_message(s, k).utime + 1000, "ENDLESS_TELEMETRY", b.data(), b.size());
            if (k == 3) {
                const auto m = endless::test::malformed_bytes(s);
                w.write(0, "ENDLESS_TELEMETRY", m.data(), m.size()); // skipped by load_telemetry
            }
        }
        w.close();
    }
    const auto run = load_telemetry(dir + "/run.lcm");
    CHECK(run.size() == 500 && run.back().cycle == 4990);
    CHECK_THROWS(InputError, load_telemetry(dir + "/run.lcm", "HIL_TELEMETRY"),
                 "no telemetry on channel HIL_TELEMETRY");
    const auto written = write_telemetry_plots(run, dir + "/", "test run");
    CHECK(written.size() == 3);
    for (const char *name : {"forces", "tracking", "latency"}) {
        CHECK_MSG(std::filesystem::file_size(dir + "/" + name + ".png") > 1000, name);
    }
    const std::string forces = endless::test::slurp(dir + "/forces.svg");
    CHECK(forces.find("cable 12") != std::string::npos &&
          forces.find("[f_min, f_max]") != std::string::npos &&
          forces.find("test run: cable forces") != std::string::npos);
    const std::string lat = endless::test::slurp(dir + "/latency.svg");
    CHECK(lat.find("max 79 us over 500 messages") != std::string::npos);

    // bad CSVs name the line and the column
    std::FILE *f = std::fopen((dir + "/bad.csv").c_str(), "w");
    std::fputs((telemetry_csv_header(2) + telemetry_csv_row(
                                              1,
                                              [] {
                                                  SequenceSpec s2;
                                                  s2.n_cables = 2;
                                                  return sequence_message(s2, 0);
                                              }(),
                                              2, 0, false))
                   .c_str(),
               f);
    std::fputs("1,2,3\n", f);
    std::fclose(f);
    CHECK_THROWS(InputError, load_telemetry(dir + "/bad.csv"),
                 "bad.csv: line 3: 3 fields, the header has");
    f = std::fopen((dir + "/bad2.csv").c_str(), "w");
    std::string row = telemetry_csv_row(1, sequence_message(s, 0), 12, 0, false);
    row.replace(row.find(",1700000000000000,"), 18, ",17e,");
    std::fputs((telemetry_csv_header(12) + row).c_str(), f);
    std::fclose(f);
    CHECK_THROWS(InputError, load_telemetry(dir + "/bad2.csv"),
                 "bad2.csv: line 2: utime: not a valid value: '17e'");
    f = std::fopen((dir + "/empty.csv").c_str(), "w");
    std::fputs(telemetry_csv_header(12).c_str(), f);
    std::fclose(f);
    CHECK_THROWS(InputError, load_telemetry(dir + "/empty.csv"), "empty.csv: no telemetry");
    std::filesystem::remove_all(dir);
}

} // namespace

int main()
{
    endless::test::run("log_round_trip", test_log_round_trip);
    endless::test::run("check_spec", test_check_spec);
    endless::test::run("validation", test_validation);
    endless::test::run("memq_sequence", test_memq_sequence);
    endless::test::run("window_and_pass", test_window_and_pass);
    endless::test::run("log_and_plots", test_log_and_plots);
    return endless::test::finish();
}
