// The temporary files being written right now (AtomicFile's `.NAME.tmpXXXXXXXX`), so that a
// fatal signal removes them instead of leaving hundreds of MB behind. Kept apart from
// src/io.cpp and small: the signal handler may only use async-signal-safe calls (unlink),
// so the registry is a fixed table of slots with an atomic state each, no allocation.
#pragma once

#include <string>

namespace bvhfit {

// Records `path` (a temporary file just created). Returns the slot to pass to
// UnregisterTempFile, or -1 when the table is full or the path too long (the file is then
// only removed by its owner, as before).
int RegisterTempFile(const std::string& path);
// The temporary file is gone (renamed into place or removed): forget it. -1 is a no-op.
void UnregisterTempFile(int slot);
// Unlinks every registered temporary file. Async-signal-safe; also callable from tests.
void RemoveRegisteredTempFiles();

// Installs handlers for SIGINT, SIGTERM, SIGHUP, SIGQUIT and SIGABRT that remove the
// registered temporary files and then re-raise the signal with its default action, so the
// exit status is the signal's as before. For the CLI's main(); idempotent.
void InstallTempFileCleanupOnSignals();

// True when `file_name` (no folder) is AtomicFile's temporary name for `output_name`:
// "." + output_name + ".tmp" + 8 lowercase hex digits.
bool IsTempNameOf(const std::string& file_name, const std::string& output_name);
// The output name a temporary file name stands for ("" when it is not one).
std::string OutputNameOfTemp(const std::string& file_name);

}  // namespace bvhfit
