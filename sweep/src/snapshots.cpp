#include "hybridlearn/sweep/snapshots.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

#include "hybridlearn/core/batch_io.hpp"
#include "hybridlearn/base/error.hpp"
#include "hybridlearn/sweep/config.hpp"
#include "hybridlearn/sweep/results.hpp"

namespace hybridlearn {
namespace fs = std::filesystem;
namespace {

constexpr char kMagic[] = "HLSNAPSHOT 1\n";  // then: config hash, learners, payload checksum lines, payload

std::string learners_line(const std::vector<int>& l) {
  std::string s;
  for (int i : l) s += (s.empty() ? "" : " ") + std::to_string(i);
  return s;
}

// The learners a snapshot file says it holds (its third line), or throws naming the file.
std::vector<int> read_learners(std::istream& in, const std::string& path, std::string* hash) {
  std::string magic(sizeof kMagic - 1, '\0');
  in.read(magic.data(), static_cast<std::streamsize>(magic.size()));
  if (!in || magic != kMagic) throw ValidationError(path, "is not a hybridlearn snapshot (damaged, or another file)");
  std::string h, line;
  if (!std::getline(in, h) || !std::getline(in, line)) throw ValidationError(path, "is truncated (in its header)");
  std::vector<int> out;
  std::istringstream ls(line);
  for (int i; ls >> i;) out.push_back(i);
  if (out.empty() || !ls.eof()) throw ValidationError(path, "is damaged (its learner list)");
  if (hash) *hash = h;
  return out;
}

}  // namespace

SnapshotStore::SnapshotStore(std::string dir, std::string config_hash) : dir_(std::move(dir)), hash_(std::move(config_hash)) {
  std::error_code ec;
  if (!fs::is_directory(dir_, ec)) return;
  // A temporary file is a write that a kill cut short (a finished one is renamed): never valid.
  for (const auto& e : fs::directory_iterator(dir_, ec))
    if (e.path().extension() == ".tmp") fs::remove(e.path(), ec);
  rescan();
}

void SnapshotStore::rescan() {
  std::error_code ec;
  if (!fs::is_directory(dir_, ec)) return;
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& e : fs::directory_iterator(dir_, ec)) {
    const std::string p = e.path().string();
    if (e.path().extension() != ".snap" || files_.count(p)) continue;
    std::ifstream in(p, std::ios::binary);
    files_[p] = read_learners(in, p, nullptr);
  }
}

std::string SnapshotStore::path_of(const std::vector<int>& l) const {
  return dir_ + "/learners-" + std::to_string(l.front()) + "-" + std::to_string(l.size()) + ".snap";
}

void SnapshotStore::save(const std::vector<int>& learners, const LearnerBatch& batch) {
  std::ostringstream payload;
  save_batch_state(batch, payload);
  const std::string state = payload.str();
  const std::string path = path_of(learners),
                    bytes = kMagic + hash_ + "\n" + learners_line(learners) + "\n" + fnv1a_hex(state) + "\n" + state;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    std::error_code ec;
    fs::create_directories(dir_, ec);
    if (ec) throw ValidationError(dir_, "cannot create the snapshot directory: " + ec.message());
  }
  write_file_atomic(path, bytes);  // outside the lock: batches write their own files at once
  std::lock_guard<std::mutex> lock(mutex_);
  files_[path] = learners;
  ++saves_;
  bytes_last_ = bytes.size();
}

bool SnapshotStore::restore(const std::vector<int>& learners, LearnerBatch& batch) {
  const std::string path = path_of(learners);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [p, ls] : files_)  // a file of another split holding one of these learners
      if (p != path)
        for (int i : ls)
          if (std::find(learners.begin(), learners.end(), i) != learners.end())
            throw ValidationError(p, "holds learner " + std::to_string(i) + " in a batch this run splits differently "
                                     "(it was written with another --batch or thread layout): resume with that "
                                     "--batch, or delete the file to run those learners again");
    if (!files_.count(path)) return false;
  }
  std::ifstream in(path, std::ios::binary);
  std::string hash;
  const std::vector<int> held = read_learners(in, path, &hash);
  if (hash != hash_)
    throw ValidationError(path, "is a snapshot of another configuration (config hash " + hash + ", this sweep " + hash_ + ")");
  if (held != learners) throw ValidationError(path, "holds learners " + learners_line(held) + ", not " + learners_line(learners));
  std::string sum;
  if (!std::getline(in, sum)) throw ValidationError(path, "is truncated (in its header)");
  const std::string state((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (fnv1a_hex(state) != sum)
    throw ValidationError(path, "is damaged or truncated (its checksum " + sum + " does not match its " +
                                    std::to_string(state.size()) + " bytes of state)");
  std::istringstream st(state);
  load_batch_state(batch, st, path);
  return true;
}

void SnapshotStore::prune(const std::function<bool(int)>& done) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto it = files_.begin(); it != files_.end();) {
    bool all = true;
    for (int i : it->second) all = all && done(i);
    if (!all) {
      ++it;
      continue;
    }
    if (std::remove(it->first.c_str()) != 0 && errno != ENOENT)
      throw ValidationError(it->first, std::string("cannot delete the finished snapshot: ") + std::strerror(errno));
    it = files_.erase(it);
  }
}

long SnapshotStore::saves() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return saves_;
}

std::size_t SnapshotStore::bytes_last() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return bytes_last_;
}

}  // namespace hybridlearn
