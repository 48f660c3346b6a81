#!/usr/bin/env sh
# Installs a built oc C library, its headers, a pkg-config file and a CMake package, so that a C,
# C++, CMake or ROS 2 project finds it with `pkg-config --cflags --libs oc` or
# `find_package(oc)` (docs/embedding.md, "Installing").
#
#   cargo build --release -p oc-capi-lib
#   oc-capi/install.sh --prefix ~/.local                     # the models of this repository
#
#   # a crate of your own (crate-type staticlib and/or cdylib, headers written by its test):
#   oc-capi/install.sh --prefix ~/.local --name quad2d --lib-dir target/release \
#       --library my_controller --headers include
#
# Options:
#   --prefix DIR     where to install (lib/, include/<name>/, lib/pkgconfig/, lib/cmake/<name>/)
#   --name NAME      the package's name for pkg-config and CMake (default: oc); CMake targets
#                    NAME::NAME (the shared library, if built) and NAME::static
#   --library LIB    the library's file stem, lib<LIB>.a / lib<LIB>.so (default: oc_capi)
#   --lib-dir DIR    where cargo wrote the library (default: target/release)
#   --headers DIR    the headers to install (default: oc-capi/include)
#   --version V      the package version (default: the workspace's, from Cargo.toml)
set -eu

prefix=""
name="oc"
library="oc_capi"
here=$(cd "$(dirname "$0")/.." && pwd)
lib_dir="$here/target/release"
headers="$here/oc-capi/include"
version=$(sed -n 's/^version = "\(.*\)"$/\1/p' "$here/Cargo.toml" | head -n 1)

while [ $# -gt 0 ]; do
  case "$1" in
    --prefix) prefix="$2"; shift 2 ;;
    --name) name="$2"; shift 2 ;;
    --library) library="$2"; shift 2 ;;
    --lib-dir) lib_dir="$2"; shift 2 ;;
    --headers) headers="$2"; shift 2 ;;
    --version) version="$2"; shift 2 ;;
    -h|--help) sed -n '2,/^set -eu/p' "$0" | grep '^#' | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "install.sh: unknown option $1 (--help lists them)" >&2; exit 2 ;;
  esac
done
[ -n "$prefix" ] || { echo "install.sh: --prefix DIR is required" >&2; exit 2; }
case "$name" in
  *[!A-Za-z0-9_]*|"") echo "install.sh: --name must be letters, digits and _: $name" >&2; exit 2 ;;
esac
static="$lib_dir/lib$library.a"
shared="$lib_dir/lib$library.so"
if [ ! -f "$static" ] && [ ! -f "$shared" ]; then
  echo "install.sh: neither $static nor $shared exists (cargo build --release first)" >&2
  exit 2
fi
ls "$headers"/*.h > /dev/null 2>&1 || { echo "install.sh: no headers in $headers" >&2; exit 2; }

mkdir -p "$prefix"
prefix=$(cd "$prefix" && pwd)
mkdir -p "$prefix/lib/pkgconfig" "$prefix/lib/cmake/$name" "$prefix/include/$name"
for f in "$static" "$shared"; do
  [ -f "$f" ] && cp "$f" "$prefix/lib/"
done
cp "$headers"/*.h "$prefix/include/$name/"

# What Rust's standard library needs from the system when the static library is linked.
system_libs="-lpthread -ldl -lm"

cat > "$prefix/lib/pkgconfig/$name.pc" <<EOF
prefix=$prefix
libdir=\${prefix}/lib
includedir=\${prefix}/include/$name

Name: $name
Description: oc optimal-control solver (C ABI of lib$library)
Version: $version
Cflags: -I\${includedir}
Libs: -L\${libdir} -l$library
Libs.private: $system_libs
EOF

# Relocatable: every path is found from this file's own folder, <prefix>/lib/cmake/<name>/.
{
  echo "# The CMake package of $name (oc's C ABI, lib$library), written by oc-capi/install.sh."
  echo "# find_package($name REQUIRED) gives the imported targets ${name}::${name} (the shared"
  echo "# library) and ${name}::static (the static one, with the system libraries it needs)."
  echo 'get_filename_component(_oc_prefix "${CMAKE_CURRENT_LIST_DIR}/../../.." ABSOLUTE)'
  if [ -f "$shared" ]; then
    echo "if(NOT TARGET ${name}::${name})"
    echo "  add_library(${name}::${name} SHARED IMPORTED)"
    echo "  set_target_properties(${name}::${name} PROPERTIES"
    echo "    IMPORTED_LOCATION \"\${_oc_prefix}/lib/lib$library.so\""
    echo "    INTERFACE_INCLUDE_DIRECTORIES \"\${_oc_prefix}/include/$name\""
    echo "    INTERFACE_LINK_LIBRARIES \"m\")"
    echo "endif()"
  fi
  if [ -f "$static" ]; then
    echo "if(NOT TARGET ${name}::static)"
    echo "  add_library(${name}::static STATIC IMPORTED)"
    echo "  set_target_properties(${name}::static PROPERTIES"
    echo "    IMPORTED_LOCATION \"\${_oc_prefix}/lib/lib$library.a\""
    echo "    INTERFACE_INCLUDE_DIRECTORIES \"\${_oc_prefix}/include/$name\""
    echo "    INTERFACE_LINK_LIBRARIES \"pthread;dl;m\")"
    echo "endif()"
  fi
  echo 'unset(_oc_prefix)'
} > "$prefix/lib/cmake/$name/${name}Config.cmake"

cat > "$prefix/lib/cmake/$name/${name}ConfigVersion.cmake" <<EOF
# Any version of $name satisfies a request for $version or lower of the same major version.
set(PACKAGE_VERSION "$version")
string(REGEX MATCH "^[0-9]+" _oc_major "\${PACKAGE_FIND_VERSION}")
string(REGEX MATCH "^[0-9]+" _oc_have "$version")
if(PACKAGE_FIND_VERSION VERSION_GREATER PACKAGE_VERSION OR NOT _oc_major STREQUAL _oc_have)
  set(PACKAGE_VERSION_COMPATIBLE FALSE)
else()
  set(PACKAGE_VERSION_COMPATIBLE TRUE)
  if(PACKAGE_FIND_VERSION STREQUAL PACKAGE_VERSION)
    set(PACKAGE_VERSION_EXACT TRUE)
  endif()
endif()
EOF

echo "installed $name into $prefix:"
echo "  pkg-config: PKG_CONFIG_PATH=$prefix/lib/pkgconfig pkg-config --cflags --libs $name"
echo "  CMake:      find_package($name REQUIRED) with CMAKE_PREFIX_PATH=$prefix"
