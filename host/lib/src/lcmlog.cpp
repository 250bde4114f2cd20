// LCM log files: reader and writer of the event log format (lcmlog.hpp).
#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "endless/host/error.hpp"
#include "endless/host/lcmlog.hpp"

namespace endless
{

namespace
{

uint64_t be(const uint8_t *p, int n)
{
    uint64_t v = 0;
    for (int i = 0; i < n; i++) {
        v = (v << 8) | p[i];
    }
    return v;
}

void put_be(std::string &out, uint64_t v, int n)
{
    for (int i = n - 1; i >= 0; i--) {
        out.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
    }
}

// a channel name longer than this is not a real log (LCM limits channels to 63 bytes)
constexpr int32_t k_max_channel = 256;

} // namespace

LcmLogReader::LcmLogReader(const std::string &path) : path_(path)
{
    f_ = std::fopen(path.c_str(), "rb");
    if (f_ == nullptr) {
        throw InputError(path + ": cannot open: " + std::strerror(errno));
    }
    struct stat st;
    if (::fstat(fileno(f_), &st) == 0 && S_ISDIR(st.st_mode)) {
        std::fclose(f_);
        f_ = nullptr;
        throw InputError(path + ": is a directory");
    }
    if (std::fseek(f_, 0, SEEK_END) != 0) {
        std::fclose(f_);
        throw InputError(path + ": cannot seek (not a regular file?)");
    }
    const long end = std::ftell(f_);
    std::rewind(f_);
    size_ = end > 0 ? static_cast<uint64_t>(end) : 0;
    uint8_t sync[4];
    if (size_ < 4 || std::fread(sync, 1, 4, f_) != 4 || be(sync, 4) != k_lcm_log_sync) {
        std::fclose(f_);
        f_ = nullptr;
        throw InputError(path + ": not an LCM log (expected the sync word 0xEDA1DA01 at byte 0)");
    }
    std::rewind(f_);
}

LcmLogReader::~LcmLogReader()
{
    if (f_ != nullptr) {
        std::fclose(f_);
    }
}

bool LcmLogReader::next(LcmLogEvent &ev)
{
    if (offset_ == size_) {
        return false;
    }
    const std::string where = path_ + ": event at byte " + std::to_string(offset_) + ": ";
    uint8_t h[28];
    if (size_ - offset_ < sizeof h || std::fread(h, 1, sizeof h, f_) != sizeof h) {
        throw InputError(where + "truncated header (" + std::to_string(size_ - offset_) +
                         " bytes left, 28 needed)");
    }
    if (be(h, 4) != k_lcm_log_sync) {
        throw InputError(where + "bad sync word (expected 0xEDA1DA01)");
    }
    const auto chan_len = static_cast<int32_t>(be(h + 20, 4));
    const auto data_len = static_cast<int32_t>(be(h + 24, 4));
    if (chan_len <= 0 || chan_len > k_max_channel) {
        throw InputError(where + "channel length " + std::to_string(chan_len) + " outside 1.." +
                         std::to_string(k_max_channel));
    }
    if (data_len < 0) {
        throw InputError(where + "negative data length " + std::to_string(data_len));
    }
    const uint64_t need = static_cast<uint64_t>(chan_len) + static_cast<uint64_t>(data_len);
    if (size_ - offset_ - sizeof h < need) {
        throw InputError(where + "truncated: channel and data need " + std::to_string(need) +
                         " bytes, " + std::to_string(size_ - offset_ - sizeof h) + " left");
    }
    ev.number = static_cast<int64_t>(be(h + 4, 8));
    ev.utime = static_cast<int64_t>(be(h + 12, 8));
    ev.channel.assign(static_cast<size_t>(chan_len), '\0');
    ev.data.resize(static_cast<size_t>(data_len));
    if (std::fread(ev.channel.data(), 1, ev.channel.size(), f_) != ev.channel.size() ||
        (data_len > 0 && std::fread(ev.data.data(), 1, ev.data.size(), f_) != ev.data.size())) {
        throw InputError(where + "read failed");
    }
    offset_ += sizeof h + need;
    return true;
}

LcmLogWriter::LcmLogWriter(const std::string &path) : path_(path)
{
    f_ = std::fopen(path.c_str(), "wb");
    if (f_ == nullptr) {
        throw Error(path + ": cannot create: " + std::strerror(errno));
    }
}

LcmLogWriter::~LcmLogWriter()
{
    if (f_ != nullptr) {
        std::fclose(f_);
    }
}

void LcmLogWriter::write(int64_t utime, const std::string &channel, const void *data, size_t size)
{
    if (f_ == nullptr) {
        throw Error(path_ + ": write after close");
    }
    if (channel.empty() || channel.size() > static_cast<size_t>(k_max_channel) ||
        size > 0x7FFFFFFFu) {
        throw Error(path_ + ": event channel or data size out of range");
    }
    std::string h;
    put_be(h, k_lcm_log_sync, 4);
    put_be(h, static_cast<uint64_t>(number_), 8);
    put_be(h, static_cast<uint64_t>(utime), 8);
    put_be(h, channel.size(), 4);
    put_be(h, size, 4);
    h += channel;
    if (std::fwrite(h.data(), 1, h.size(), f_) != h.size() ||
        (size > 0 && std::fwrite(data, 1, size, f_) != size)) {
        throw Error(path_ + ": write failed: " + std::strerror(errno));
    }
    number_++;
}

void LcmLogWriter::close()
{
    if (f_ == nullptr) {
        return;
    }
    const bool ok = std::fflush(f_) == 0;
    const bool closed = std::fclose(f_) == 0;
    f_ = nullptr;
    if (!ok || !closed) {
        throw Error(path_ + ": write failed on close");
    }
}

bool is_lcm_log(const std::string &path)
{
    FILE *f = std::fopen(path.c_str(), "rb");
    if (f == nullptr) {
        return false;
    }
    uint8_t sync[4];
    const bool ok = std::fread(sync, 1, 4, f) == 4 && be(sync, 4) == k_lcm_log_sync;
    std::fclose(f);
    return ok;
}

} // namespace endless
