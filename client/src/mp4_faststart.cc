#include "embert/client/mp4_faststart.h"

#include <cerrno>
#include <cstdio>

#include "absl/strings/str_cat.h"

extern "C" {
#include <libavformat/avformat.h>
#include <libavutil/error.h>
}

namespace embert::client {
namespace {

std::string AvError(int code) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(code, buf, sizeof(buf));
  return buf;
}

absl::Status Failed(const std::string& what, const std::string& path, int code) {
  return absl::InternalError(absl::StrCat(what, " ", path, ": ", AvError(code)));
}

// the two files and the packet, released on every path
struct Remux {
  AVFormatContext* in = nullptr;
  AVFormatContext* out = nullptr;
  AVPacket* packet = av_packet_alloc();
  ~Remux() {
    av_packet_free(&packet);
    avformat_close_input(&in);
    if (out != nullptr && out->pb != nullptr) avio_closep(&out->pb);
    avformat_free_context(out);
  }
};

absl::Status OpenOutput(Remux& r, const std::string& out) {
  if (int e = avformat_alloc_output_context2(&r.out, nullptr, "mp4", out.c_str()); e < 0) {
    return Failed("cannot make", out, e);
  }
  for (unsigned i = 0; i < r.in->nb_streams; ++i) {
    AVStream* s = avformat_new_stream(r.out, nullptr);
    if (s == nullptr) return Failed("cannot add a stream to", out, AVERROR(ENOMEM));
    if (int e = avcodec_parameters_copy(s->codecpar, r.in->streams[i]->codecpar); e < 0) {
      return Failed("cannot copy a stream to", out, e);
    }
    s->codecpar->codec_tag = 0;  // the muxer picks the tag (avc1)
    s->time_base = r.in->streams[i]->time_base;
  }
  if (int e = avio_open(&r.out->pb, out.c_str(), AVIO_FLAG_WRITE); e < 0)
    return Failed("cannot open", out, e);
  AVDictionary* options = nullptr;
  av_dict_set(&options, "movflags", "+faststart", 0);
  const int e = avformat_write_header(r.out, &options);
  av_dict_free(&options);
  return e < 0 ? Failed("cannot write", out, e) : absl::OkStatus();
}

absl::Status CopyPackets(Remux& r, const std::string& in, const std::string& out) {
  for (;;) {
    const int e = av_read_frame(r.in, r.packet);
    if (e == AVERROR_EOF) break;
    if (e < 0) return Failed("cannot read", in, e);
    const AVStream* from = r.in->streams[r.packet->stream_index];
    const AVStream* to = r.out->streams[r.packet->stream_index];
    av_packet_rescale_ts(r.packet, from->time_base, to->time_base);
    r.packet->pos = -1;
    if (int w = av_interleaved_write_frame(r.out, r.packet); w < 0) return Failed("cannot write", out, w);
  }
  // the trailer writes moov, then moves it in front of mdat (faststart)
  if (int e = av_write_trailer(r.out); e < 0) return Failed("cannot finish", out, e);
  return absl::OkStatus();
}

}  // namespace

absl::Status RemuxFaststart(const std::string& in, const std::string& out) {
  absl::Status s;
  {
    Remux r;
    if (int e = avformat_open_input(&r.in, in.c_str(), nullptr, nullptr); e < 0)
      return Failed("cannot open", in, e);
    if (int e = avformat_find_stream_info(r.in, nullptr); e < 0) return Failed("cannot read", in, e);
    s = OpenOutput(r, out);
    if (s.ok()) s = CopyPackets(r, in, out);
  }
  if (!s.ok()) std::remove(out.c_str());
  return s;
}

}  // namespace embert::client
