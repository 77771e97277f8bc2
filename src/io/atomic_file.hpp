// Crash-safe file replacement: write a sibling temporary file, make it durable, then rename it
// over the final name. On POSIX a rename within one directory is atomic, so a reader (ParaView,
// a restart) sees either the complete old file or the complete new one, never a torn write.
#pragma once

#include <cstddef>
#include <string>

namespace shoal::io {

/// @brief Name of the temporary sibling used while writing @p final_path.
///
/// The result lives in the same directory (rename is only atomic within one file system) and is
/// hidden and process-specific: "dir/out.h5" becomes "dir/.out.h5.tmp.<pid>". Two threads of
/// one process must therefore not write the same final path at the same time.
/// @throws std::runtime_error if @p final_path is empty or ends in '/'.
std::string temporary_path_for(const std::string& final_path);

/// @brief Makes @p tmp_path durable (fsync) and atomically renames it to @p final_path.
///
/// An existing @p final_path is replaced. The containing directory is fsynced afterwards on a
/// best-effort basis so the rename itself survives a crash. On failure @p tmp_path is left in
/// place: the caller created it and decides whether to remove it.
/// @throws std::runtime_error("shoal::io: ...") naming both paths.
void commit_file(const std::string& tmp_path, const std::string& final_path);

/// @brief Atomically replaces the file at @p path with @p content.
///
/// Writes temporary_path_for(path), flushes and fsyncs it, then renames it over @p path. On any
/// failure the temporary file is removed and @p path is untouched.
/// @throws std::runtime_error("shoal::io: ...") naming @p path.
void write_text_file_atomic(const std::string& path, const std::string& content);

/// @brief Drops the rows of the CSV table at @p path whose first column (a time) is above
/// @p t_max, keeping its header line; atomically, and only if something is dropped. A run
/// restarted from a checkpoint older than its last logged row (a kill without the exit
/// checkpoint: the frame checkpoint before it is used) would otherwise log that stretch twice.
/// A missing file is left missing. @returns the number of rows dropped.
/// @throws std::runtime_error("shoal::io: ...") naming @p path if it cannot be read or written.
std::size_t trim_csv_rows_after(const std::string& path, double t_max);

}  // namespace shoal::io
