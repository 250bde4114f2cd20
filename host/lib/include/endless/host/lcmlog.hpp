// LCM log files (the format lcm-logger writes and lcm-logplayer reads), without liblcm.
//
// A log is a sequence of events, each: sync word 0xEDA1DA01 (u32), event number (i64),
// timestamp (i64, us since the epoch, the logger's receive time), channel length (i32),
// data length (i32), channel (bytes, no terminator), data; every integer big-endian.
// Host only; the reader never allocates more than the file holds.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace endless
{

constexpr uint32_t k_lcm_log_sync = 0xEDA1DA01u;

struct LcmLogEvent {
    int64_t number = 0; // event number in the log (lcm-logger counts from 0)
    int64_t utime = 0;  // [us] receive time written by the logger
    std::string channel;
    std::vector<uint8_t> data;
};

// Sequential reader. The constructor throws InputError naming the path when the file
// cannot be opened or does not start with the sync word; next() throws InputError naming
// the path, the byte offset and what was wrong for a corrupt or truncated event.
class LcmLogReader
{
  public:
    explicit LcmLogReader(const std::string &path);
    ~LcmLogReader();
    LcmLogReader(const LcmLogReader &) = delete;
    LcmLogReader &operator=(const LcmLogReader &) = delete;
    // the next event into `ev`; false at the clean end of the file
    bool next(LcmLogEvent &ev);

  private:
    std::string path_;
    FILE *f_ = nullptr;
    uint64_t offset_ = 0, size_ = 0;
};

// Writer (tests, and tools that produce logs lcm-logplayer can replay). The constructor
// throws Error naming the path when it cannot be created; write() throws Error on a
// failed write. Events are numbered from 0 in the order written.
class LcmLogWriter
{
  public:
    explicit LcmLogWriter(const std::string &path);
    ~LcmLogWriter();
    LcmLogWriter(const LcmLogWriter &) = delete;
    LcmLogWriter &operator=(const LcmLogWriter &) = delete;
    void write(int64_t utime, const std::string &channel, const void *data, size_t size);
    void close(); // flush and close; throws Error if the flush fails

  private:
    std::string path_;
    FILE *f_ = nullptr;
    int64_t number_ = 0;
};

// True when the file starts with the LCM log sync word (false if it cannot be read).
bool is_lcm_log(const std::string &path);

} // namespace endless
