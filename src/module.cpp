#include "src/module.h"

#include <dlfcn.h>
#include <link.h>
#include <unistd.h>

#include <cstdlib>
#include <map>
#include <memory>
#include <mutex>

#include <fmt/format.h>

#ifndef BVHFIT_INSTALL_LIBDIR
#define BVHFIT_INSTALL_LIBDIR "lib"
#endif
#ifndef BVHFIT_INSTALL_FULL_LIBDIR
#define BVHFIT_INSTALL_FULL_LIBDIR ""
#endif

namespace bvhfit {
namespace {

std::string ParentDir(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

std::string ExecutablePath() {
  std::string buffer(4096, '\0');
  const ssize_t n = ::readlink("/proc/self/exe", buffer.data(), buffer.size());
  if (n <= 0 || static_cast<size_t>(n) >= buffer.size()) return std::string();
  buffer.resize(static_cast<size_t>(n));
  return buffer;
}

// The file this function was linked into: the executable for a static link, the Python
// extension (or another host library) otherwise.
std::string ThisObjectPath() {
  Dl_info info{};
  if (::dladdr(reinterpret_cast<void*>(&ThisObjectPath), &info) == 0 || info.dli_fname == nullptr) return std::string();
  const std::string name = info.dli_fname;
  return name.find('/') == std::string::npos ? std::string() : name;
}

void AddDir(const std::string& dir, std::vector<std::string>* dirs) {
  for (const std::string& e : *dirs) {
    if (e == dir) return;
  }
  dirs->push_back(dir);
}

void AddBinDir(const std::string& object_path, std::vector<std::string>* dirs) {
  if (object_path.empty()) return;
  const std::string dir = ParentDir(object_path);
  AddDir(dir, dirs);
  AddDir(dir + "/../lib", dirs);
  AddDir(dir + "/../" BVHFIT_INSTALL_LIBDIR, dirs);
}

// The folders the dynamic loader searches for the program's own libraries (its RUNPATH or
// RPATH first, then LD_LIBRARY_PATH and the system's), asked of the loader. dlopen() by file
// name alone uses the RUNPATH only of the object that calls it, and a sanitizer's dlopen
// interceptor makes that call its own: so the folders are tried by full path.
void AddProgramLibraryPath(std::vector<std::string>* dirs) {
  void* program = ::dlopen(nullptr, RTLD_LAZY | RTLD_NOLOAD);
  if (program == nullptr) return;
  Dl_serinfo size{};
  if (::dlinfo(program, RTLD_DI_SERINFOSIZE, &size) == 0 && size.dls_size >= sizeof(Dl_serinfo)) {
    std::unique_ptr<Dl_serinfo, void (*)(void*)> info(static_cast<Dl_serinfo*>(std::malloc(size.dls_size)), std::free);
    if (info) {
      info->dls_size = size.dls_size;
      info->dls_cnt = size.dls_cnt;
      if (::dlinfo(program, RTLD_DI_SERINFO, info.get()) == 0) {
        for (unsigned i = 0; i < info->dls_cnt; ++i) {
          const char* dir = info->dls_serpath[i].dls_name;
          if (dir != nullptr && dir[0] == '/') AddDir(dir, dirs);
        }
      }
    }
  }
  ::dlclose(program);
}

struct LoadedModule {
  std::string path;
  void* handle = nullptr;
};

// One per module file: its own lock, so loading one module (Ceres, prefetched on one
// thread) never holds up another (Assimp, read on the other).
struct ModuleSlot {
  std::mutex mutex;
  LoadedModule module;  // handle null until loaded
};

struct ModuleRegistry {
  std::mutex mutex;  // guards the map only
  std::map<std::string, std::unique_ptr<ModuleSlot>> by_file;
};

ModuleRegistry& Registry() {
  static ModuleRegistry registry;  // made on first use, so start-up pays nothing
  return registry;
}

ModuleSlot& SlotOf(const char* file_name) {
  ModuleRegistry& registry = Registry();
  std::lock_guard<std::mutex> lock(registry.mutex);
  std::unique_ptr<ModuleSlot>& slot = registry.by_file[file_name];
  if (!slot) slot = std::make_unique<ModuleSlot>();
  return *slot;
}

const char* ModuleDirFromEnvironment() {
  const char* env = std::getenv("BVHFIT_MODULE_DIR");
  return env != nullptr && *env != '\0' ? env : nullptr;
}

// dlopen()s the first `file_name` found in the search folders; the error lists every try.
Status OpenModule(const char* file_name, const std::string& purpose, LoadedModule* out) {
  std::string tried;
  for (const std::string& dir : ModuleSearchDirs()) {
    const std::string path = dir + "/" + file_name;
    // RTLD_NOW: a module that does not fit this executable fails here, with dlerror's
    // text, not at a later call. RTLD_LOCAL: its Assimp/Cairo symbols stay out of the
    // global scope (libdraco's copy of tinygltf must never bind calls made from src/).
    void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (handle != nullptr) {
      out->path = path;
      out->handle = handle;
      return Status::Ok();
    }
    // dlerror() names the path itself ("PATH: reason"); the reason alone follows ours.
    const char* error = ::dlerror();
    std::string why = error != nullptr && *error != '\0' ? error : "dlopen failed";
    if (why.compare(0, path.size() + 2, path + ": ") == 0) why.erase(0, path.size() + 2);
    tried += fmt::format("\n  {}: {}", path, why);
  }
  // Last, the dynamic loader's own search by file name: the RUNPATH of the program
  // (find_package(bvhfit) and bvhfit.pc give consumers one to the installed libdir),
  // LD_LIBRARY_PATH, the system folders. Not with BVHFIT_MODULE_DIR, which is exact.
  if (!ModuleDirFromEnvironment()) {
    if (void* handle = ::dlopen(file_name, RTLD_NOW | RTLD_LOCAL); handle != nullptr) {
      out->path = file_name;
      out->handle = handle;
      return Status::Ok();
    }
    const char* error = ::dlerror();
    tried += fmt::format("\n  {} (RUNPATH, LD_LIBRARY_PATH, system folders): {}", file_name,
                         error != nullptr && *error != '\0' ? error : "dlopen failed");
  }
  return Status::Error(fmt::format("{} needs the module {}, which could not be loaded (set BVHFIT_MODULE_DIR to the "
                                   "folder that holds it); tried:{}", purpose, file_name, tried));
}

}  // namespace

std::vector<std::string> ModuleSearchDirs() {
  std::vector<std::string> dirs;
  if (const char* env = ModuleDirFromEnvironment()) {
    dirs.emplace_back(env);
    return dirs;
  }
  AddBinDir(ExecutablePath(), &dirs);
  AddBinDir(ThisObjectPath(), &dirs);
  // A program linked against the installed static libraries, wherever it sits.
  if (*BVHFIT_INSTALL_FULL_LIBDIR != '\0') AddDir(BVHFIT_INSTALL_FULL_LIBDIR, &dirs);
  AddProgramLibraryPath(&dirs);
  return dirs;
}

Status LoadModuleTable(const char* file_name, const char* factory_symbol, std::size_t expected_table_size,
                       const std::string& purpose, const void** table) {
  ModuleSlot& slot = SlotOf(file_name);
  std::lock_guard<std::mutex> lock(slot.mutex);
  if (slot.module.handle == nullptr) {
    // A failure is not kept: the next call tries again (and reports it again).
    if (Status s = OpenModule(file_name, purpose, &slot.module); !s) return s;
  }
  const LoadedModule& module = slot.module;
  ::dlerror();
  void* symbol = ::dlsym(module.handle, factory_symbol);
  if (symbol == nullptr) {
    const char* why = ::dlerror();
    return Status::Error(fmt::format("{} needs {} from the module {}: {}", purpose, factory_symbol, module.path,
                                     why ? why : "symbol not found"));
  }
  using Factory = const void* (*)();
  const void* result = reinterpret_cast<Factory>(symbol)();
  const ModuleAbi* abi = static_cast<const ModuleAbi*>(result);
  if (abi == nullptr || abi->abi != kModuleAbi || abi->table_size != expected_table_size) {
    return Status::Error(fmt::format("{}: the module {} was built for another bvhfit (interface {} of {} bytes, "
                                     "expected {} of {}); rebuild it with this executable", purpose, module.path,
                                     abi ? abi->abi : 0, abi ? abi->table_size : 0, kModuleAbi, expected_table_size));
  }
  *table = result;
  return Status::Ok();
}

std::vector<std::string> LoadedObjectPaths() {
  std::vector<std::string> paths;
  ::dl_iterate_phdr(
      [](dl_phdr_info* info, size_t, void* data) {
        if (info->dlpi_name != nullptr && info->dlpi_name[0] != '\0') {
          static_cast<std::vector<std::string>*>(data)->emplace_back(info->dlpi_name);
        }
        return 0;
      },
      &paths);
  return paths;
}

}  // namespace bvhfit
