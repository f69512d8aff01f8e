#include "services/file_transfer.h"

#include <spdlog/spdlog.h>

#include <algorithm>

#include "plant/common/error.h"

namespace phevsim::services {

FileFetcher::FileFetcher(Node& node, ContentStore& store, std::string requester)
    : requests_(node.writer<dds::FileRequestPubSubType>(topic::kFileRequest, TopicKind::kLog)),
      chunks_(node.reader<dds::FileChunkPubSubType>(topic::kFileChunk, TopicKind::kLog)),
      store_(store),
      requester_(std::move(requester)) {}

bool FileFetcher::ready(const config::ScenarioSpec& shipped) {
  const std::vector<std::string> missing = missing_content(shipped, store_);
  const auto now = std::chrono::steady_clock::now();
  for (const std::string& sha : missing) {
    auto at = asked_.find(sha);
    if (at == asked_.end()) {
      at = asked_.emplace(sha, Asked{now, {}}).first;
    } else if (now - at->second.first > std::chrono::milliseconds(kFileWait_ms)) {
      throw Error(ErrorCode::kInput, "content " + sha + " (a file the scenario names) did not come from the farm in " +
                                         std::to_string(kFileWait_ms / 1000) + " s");
    }
    if (at->second.last != std::chrono::steady_clock::time_point{} &&
        now - at->second.last < std::chrono::milliseconds(kFileRequestRetry_ms)) {
      continue;
    }
    dds::FileRequest r;
    r.requester(requester_.substr(0, dds::kWorkerNameMaxLength));
    r.sha256(sha);
    if (!requests_.write(r)) spdlog::error("cannot ask for content {}", sha);
    at->second.last = now;
  }
  return missing.empty();
}

void FileFetcher::receive() {
  in_.clear();
  chunks_.drain(in_);
  for (auto& c : in_) {
    const std::string sha = c.sha256().to_string();
    if (asked_.count(sha) == 0 || store_.has(sha)) continue;  // not ours, or already here
    if (c.size() > kFileMaxBytes || c.count() == 0 || c.index() >= c.count() ||
        c.count() != std::max<uint64_t>(1, (c.size() + dds::kFileChunkMaxBytes - 1) / dds::kFileChunkMaxBytes)) {
      spdlog::error("content {}: a chunk {} of {} for {} bytes is malformed (at most {} bytes); dropped", sha,
                    c.index(), c.count(), c.size(), kFileMaxBytes);
      continue;
    }
    Partial& p = partial_[sha];
    if (p.count != c.count() || p.size != c.size()) {
      p = Partial{c.size(), c.count(), std::vector<std::string>(c.count()), std::vector<bool>(c.count()), 0};
    }
    if (p.got[c.index()]) continue;  // a repeated answer
    p.chunks[c.index()].assign(c.bytes().begin(), c.bytes().end());
    p.got[c.index()] = true;
    ++p.received;
    if (p.received < p.count) continue;
    std::string bytes;
    bytes.reserve(p.size);
    for (const auto& part : p.chunks) bytes += part;
    partial_.erase(sha);
    try {
      if (bytes.size() != c.size()) {
        throw Error(ErrorCode::kInput, "content " + sha + ": " + std::to_string(bytes.size()) + " bytes received of " +
                                           std::to_string(c.size()));
      }
      store_.put_verified(sha, bytes);
      asked_.erase(sha);
    } catch (const std::exception& e) {
      spdlog::error("{}; asked for again", e.what());
      asked_[sha].last = {};  // ask again at once
    }
  }
}

FileServer::FileServer(Node& node, const ContentStore& store)
    : requests_(node.reader<dds::FileRequestPubSubType>(topic::kFileRequest, TopicKind::kLog)),
      chunks_(node.writer<dds::FileChunkPubSubType>(topic::kFileChunk, TopicKind::kLog)),
      store_(store) {
  out_.bytes().reserve(dds::kFileChunkMaxBytes);
}

void FileServer::serve() {
  in_.clear();
  requests_.drain(in_);
  std::set<std::string> answered;  // one answer per file per call: all askers read it
  for (const auto& r : in_) {
    const std::string sha = r.sha256().to_string();
    if (!answered.insert(sha).second || sha.size() != kSha256HexLength || !store_.has(sha)) continue;
    std::string bytes;
    try {
      bytes = store_.read(sha);
    } catch (const std::exception& e) {
      spdlog::error("cannot serve content {} to {}: {}", sha, r.requester().to_string(), e.what());
      continue;
    }
    const uint64_t chunk = dds::kFileChunkMaxBytes;
    const uint32_t count = static_cast<uint32_t>(std::max<uint64_t>(1, (bytes.size() + chunk - 1) / chunk));
    out_.sha256(sha);
    out_.size(bytes.size());
    out_.count(count);
    for (uint32_t i = 0; i < count; ++i) {
      const size_t begin = static_cast<size_t>(i) * chunk;
      const size_t end = std::min<size_t>(bytes.size(), begin + chunk);
      out_.index(i);
      out_.bytes().assign(bytes.begin() + static_cast<std::ptrdiff_t>(begin),
                          bytes.begin() + static_cast<std::ptrdiff_t>(end));
      if (!chunks_.write(out_)) {
        spdlog::error("cannot publish content {} to {}", sha, r.requester().to_string());
        break;
      }
    }
  }
}

}  // namespace phevsim::services
