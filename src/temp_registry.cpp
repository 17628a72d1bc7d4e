#include "src/temp_registry.h"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstring>

namespace bvhfit {
namespace {

// Enough for every thread of a batch writing a few files at once.
constexpr int kSlots = 256;
constexpr size_t kMaxPath = 1024;

enum SlotState : int { kFree = 0, kFilling = 1, kLive = 2, kClaimed = 3 };

// Zero-initialised members make Slot's constructor constexpr, so the 256 KiB table is
// constant-initialised into .bss: untouched until a file is registered. (With `path` left
// uninitialised it was built by a dynamic initialiser at start-up, writing every slot's
// state: 65 page faults, 15% of `bvhfit --version`'s, issue 16.)
struct Slot {
  std::atomic<int> state{kFree};
  char path[kMaxPath] = {};
};
Slot g_slots[kSlots];
// Fails to compile if Slot ever needs a dynamic initialiser again (C++17 has no constinit).
[[maybe_unused]] constexpr Slot kConstantInitialised{};

void OnFatalSignal(int signal_number) {
  RemoveRegisteredTempFiles();
  // SA_RESETHAND restored the default action; the signal is delivered again on return.
  ::raise(signal_number);
}

}  // namespace

int RegisterTempFile(const std::string& path) {
  if (path.size() + 1 > kMaxPath) return -1;
  for (int i = 0; i < kSlots; ++i) {
    int expected = kFree;
    if (!g_slots[i].state.compare_exchange_strong(expected, kFilling, std::memory_order_acquire)) continue;
    std::memcpy(g_slots[i].path, path.c_str(), path.size() + 1);
    g_slots[i].state.store(kLive, std::memory_order_release);
    return i;
  }
  return -1;
}

void UnregisterTempFile(int slot) {
  if (slot < 0 || slot >= kSlots) return;
  int expected = kLive;
  // kClaimed: a handler is unlinking it; the process is about to die, leave the slot.
  g_slots[slot].state.compare_exchange_strong(expected, kFree, std::memory_order_acq_rel);
}

void RemoveRegisteredTempFiles() {
  for (int i = 0; i < kSlots; ++i) {
    int expected = kLive;
    // Claiming first: a slot being filled or reused is never read half-written.
    if (g_slots[i].state.compare_exchange_strong(expected, kClaimed, std::memory_order_acquire)) {
      ::unlink(g_slots[i].path);
    }
  }
}

void InstallTempFileCleanupOnSignals() {
  struct sigaction action;
  std::memset(&action, 0, sizeof action);
  action.sa_handler = OnFatalSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESETHAND;
  for (int signal_number : {SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGABRT}) {
    struct sigaction old;
    // A signal the caller's parent set to ignore (nohup, `&` in some shells) stays ignored.
    if (::sigaction(signal_number, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
    ::sigaction(signal_number, &action, nullptr);
  }
}

std::string OutputNameOfTemp(const std::string& file_name) {
  constexpr size_t kHex = 8;
  const std::string marker = ".tmp";
  if (file_name.size() < 1 + 1 + marker.size() + kHex || file_name[0] != '.') return "";
  const size_t hex_at = file_name.size() - kHex;
  for (size_t i = hex_at; i < file_name.size(); ++i) {
    const char c = file_name[i];
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return "";
  }
  if (file_name.compare(hex_at - marker.size(), marker.size(), marker) != 0) return "";
  return file_name.substr(1, hex_at - marker.size() - 1);
}

bool IsTempNameOf(const std::string& file_name, const std::string& output_name) {
  return !output_name.empty() && OutputNameOfTemp(file_name) == output_name;
}

}  // namespace bvhfit
