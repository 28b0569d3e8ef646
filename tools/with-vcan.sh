#!/usr/bin/env bash
# with-vcan.sh — run a command with virtual CAN interfaces (vcan) up.
#
#   tools/with-vcan.sh [--ifaces vcan0,vcan1,...] [--fd] [--timeout SEC] [--mode auto|native|qemu] \
#                      -- COMMAND [ARGS...]
#
#   --ifaces LIST   comma-separated interfaces to create (default vcan0,...,vcan5)
#   --fd            create them with MTU 72 (CAN FD frames; classic frames still pass)
#   --timeout SEC   kill COMMAND (in QEMU mode: the whole guest, boot included) after SEC
#                   seconds; 0 = never (default 1800)
#   --mode MODE     auto (default): native if possible, else QEMU; native or qemu: force one
#   --print-mode    run nothing: print the mode a run would use (native or qemu) and exit 0
#                   (natively it creates the interfaces it lacks to find out, and removes those
#                   again; ones that existed but were down are left up)
#
# Natively, when the host kernel has SocketCAN (ip link add ... type vcan works, or the
# interfaces already exist): the interfaces are brought up, COMMAND runs, and the interfaces this
# script created are removed again.
#
# Otherwise COMMAND runs inside a throw-away QEMU guest (TCG) that boots Debian's own kernel
# (package linux-image-amd64) with a busybox initramfs and the host root filesystem shared over
# 9p, so the guest runs the very binaries of this checkout against a real kernel vcan. The
# command's stdout/stderr are streamed to ours and its exit status becomes ours.
#
# Exit status: COMMAND's; 124 on timeout; 125 if the guest never reported a status (boot failure,
# kernel panic, ...) or the interfaces could not be set up; 2 on usage errors.
#
# Environment:
#   DOCKHIL_VCAN_MODE=auto|native|qemu   same as --mode (default auto)
#   DOCKHIL_VCAN_DEBUG=1                 stream the guest console to stderr, keep the job dir
#   DOCKHIL_VCAN_MEM=2048  DOCKHIL_VCAN_SMP=2   guest RAM (MiB) and CPUs
#   DOCKHIL_VCAN_CACHE=DIR               cache dir (default /var/cache/dockhil-vcan if writable,
#                                        else ${XDG_CACHE_HOME:-~/.cache}/dockhil-vcan)
#   DOCKHIL_VCAN_KERNEL=VERSION          kernel to boot (default: newest in /boot with vcan.ko)
#   DOCKHIL_VCAN_9P_OPTS=cache=loose     extra 9p mount options for the host root (cache=none:
#                                        strict coherence, slower)
#   DOCKHIL_VCAN_TCG=thread=single       QEMU TCG options (thread=multi: one host thread per vCPU)
#   DOCKHIL_VCAN_CPU=max                 QEMU -cpu model
# COMMAND sees DOCKHIL_VCAN_IFACES="vcan0 ..." and, inside the guest, DOCKHIL_IN_VCAN_GUEST=1.
# In the guest COMMAND runs as root in the same working directory with the caller's exported
# environment; / is the host's (9p, writable), /dev/shm a tmpfs, lo is up with a multicast route.
# See docs/vcan.md.
set -uo pipefail

PROG=with-vcan
# Bump when the initramfs layout or /init changes (part of the cache key).
INITRAMFS_FORMAT=1

die()  { echo "$PROG: $*" >&2; exit 2; }
warn() { echo "$PROG: $*" >&2; }
dbg()  { if [ "${DOCKHIL_VCAN_DEBUG:-0}" = 1 ]; then echo "$PROG: [debug] $*" >&2; fi; }

usage() {
  sed -n '2,/^set -uo/{/^set -uo/d;s/^# \{0,1\}//;p}' "$0"
}

# ---------------------------------------------------------------------------------------------
# Arguments
IFACES_CSV="vcan0,vcan1,vcan2,vcan3,vcan4,vcan5"   # the six buses of config/validation.yaml
TIMEOUT=1800
FD_MTU=0
MODE="${DOCKHIL_VCAN_MODE:-auto}"
PRINT_MODE=0
while [ $# -gt 0 ]; do
  case "$1" in
    --ifaces)    [ $# -ge 2 ] || die "--ifaces needs a value"; IFACES_CSV=$2; shift 2 ;;
    --ifaces=*)  IFACES_CSV=${1#*=}; shift ;;
    --fd)        FD_MTU=1; shift ;;
    --timeout)   [ $# -ge 2 ] || die "--timeout needs a value"; TIMEOUT=$2; shift 2 ;;
    --timeout=*) TIMEOUT=${1#*=}; shift ;;
    --mode)      [ $# -ge 2 ] || die "--mode needs a value"; MODE=$2; shift 2 ;;
    --mode=*)    MODE=${1#*=}; shift ;;
    --print-mode) PRINT_MODE=1; shift ;;
    -h|--help)   usage; exit 0 ;;
    --)          shift; break ;;
    -*)          die "unknown option $1 (try --help)" ;;
    *)           break ;;
  esac
done
[ $# -gt 0 ] || [ "$PRINT_MODE" = 1 ] || die "no command given (usage: $0 [--ifaces a,b] [--timeout SEC] -- COMMAND [ARGS...])"
[[ "$TIMEOUT" =~ ^[0-9]+$ ]] || die "--timeout must be a whole number of seconds (0 = none)"
case "$MODE" in auto|native|qemu) ;; *) die "--mode must be auto, native or qemu" ;; esac

IFS=', ' read -r -a IFACES <<<"$IFACES_CSV"
[ "${#IFACES[@]}" -gt 0 ] || die "--ifaces is empty"
for i in "${IFACES[@]}"; do
  [[ "$i" =~ ^[A-Za-z0-9_.-]{1,15}$ ]] || die "bad interface name '$i'"
done

SUDO=""
if [ "$(id -u)" -ne 0 ] && command -v sudo >/dev/null 2>&1; then SUDO="sudo -n"; fi
IP=$(command -v ip || echo /sbin/ip)

# ---------------------------------------------------------------------------------------------
# Native mode
CREATED=()
native_cleanup() {
  local i
  for i in "${CREATED[@]}"; do $SUDO "$IP" link del dev "$i" 2>/dev/null || true; done
  CREATED=()
}

# Try to get all interfaces natively. Returns 0 on success; on failure removes what it created.
native_setup() {
  local i
  $SUDO modprobe -q vcan 2>/dev/null || true
  for i in "${IFACES[@]}"; do
    if "$IP" link show dev "$i" >/dev/null 2>&1; then continue; fi
    if $SUDO "$IP" link add dev "$i" type vcan 2>/dev/null; then
      CREATED+=("$i")
      [ "$FD_MTU" = 1 ] && $SUDO "$IP" link set dev "$i" mtu 72
    else
      native_cleanup
      return 1
    fi
  done
  for i in "${IFACES[@]}"; do
    if ! "$IP" link show dev "$i" 2>/dev/null | head -n1 | grep -q '[<,]UP[,>]'; then
      if ! $SUDO "$IP" link set dev "$i" up; then
        warn "cannot bring $i up"
        native_cleanup
        return 1
      fi
    fi
  done
  return 0
}

run_native() {
  echo "$PROG: native vcan" >&2
  trap native_cleanup EXIT
  trap 'native_cleanup; exit 130' INT
  trap 'native_cleanup; exit 143' TERM
  local rc
  export DOCKHIL_VCAN_IFACES="${IFACES[*]}"
  if [ "$TIMEOUT" -eq 0 ]; then
    "$@"; rc=$?
  elif [ -t 0 ]; then
    timeout --foreground -k 10 "$TIMEOUT" "$@"; rc=$?
  else
    timeout -k 10 "$TIMEOUT" "$@"; rc=$?
  fi
  if [ "$rc" -eq 124 ] && [ "$TIMEOUT" -ne 0 ]; then warn "timed out after ${TIMEOUT}s"; fi
  native_cleanup
  exit "$rc"
}

if [ "$PRINT_MODE" = 1 ]; then
  if [ "$MODE" != qemu ] && native_setup; then native_cleanup; echo native; exit 0; fi
  [ "$MODE" = native ] && { warn "native vcan requested but 'ip link add ... type vcan' failed"; exit 125; }
  echo qemu; exit 0
fi
if [ "$MODE" != qemu ]; then
  if native_setup; then run_native "$@"; fi
  [ "$MODE" = native ] && { warn "native vcan requested but 'ip link add ... type vcan' failed"; exit 125; }
fi

# ---------------------------------------------------------------------------------------------
# QEMU mode: find the kernel
need() { command -v "$1" >/dev/null 2>&1 || { warn "missing '$1' (package $2); run tools/setup.sh"; exit 125; }; }
need qemu-system-x86_64 qemu-system-x86
need cpio cpio
need depmod kmod
need timeout coreutils
need flock util-linux
BUSYBOX=""
for b in /bin/busybox /usr/bin/busybox; do
  [ -x "$b" ] || continue
  bb_banner=$(LC_ALL=C "$b" 2>&1 || true)
  if [[ "$bb_banner" == BusyBox* ]] && ! ldd "$b" >/dev/null 2>&1; then   # statically linked
    BUSYBOX=$b; break
  fi
done
[ -n "$BUSYBOX" ] || { warn "no static busybox found (package busybox-static); run tools/setup.sh"; exit 125; }

# Kernel: newest /boot/vmlinuz-<ver> whose /lib/modules/<ver> ships vcan.
pick_kernel() {
  local v
  if [ -n "${DOCKHIL_VCAN_KERNEL:-}" ]; then echo "$DOCKHIL_VCAN_KERNEL"; return; fi
  for v in $(ls /boot/vmlinuz-* 2>/dev/null | sed 's|^/boot/vmlinuz-||' | sort -rV); do
    if ls /lib/modules/"$v"/kernel/drivers/net/can/vcan.ko* >/dev/null 2>&1; then echo "$v"; return; fi
  done
}
KVER=$(pick_kernel)
if [ -z "$KVER" ] || [ ! -r "/boot/vmlinuz-$KVER" ] || [ ! -d "/lib/modules/$KVER" ]; then
  warn "no SocketCAN in this kernel and no usable Debian kernel for the QEMU guest"
  warn "(need /boot/vmlinuz-<ver> and /lib/modules/<ver> with vcan: package linux-image-amd64; run tools/setup.sh)"
  exit 125
fi
KMODS=/lib/modules/$KVER
KPKGVER=$(dpkg-query -W -f='${Version}' "linux-image-$KVER" 2>/dev/null || true)

# ---------------------------------------------------------------------------------------------
# Cache: vmlinuz + initramfs, keyed by kernel version and the initramfs recipe.
if [ -n "${DOCKHIL_VCAN_CACHE:-}" ]; then
  CACHE_ROOT=$DOCKHIL_VCAN_CACHE
elif mkdir -p /var/cache/dockhil-vcan 2>/dev/null && [ -w /var/cache/dockhil-vcan ]; then
  CACHE_ROOT=/var/cache/dockhil-vcan
else
  CACHE_ROOT=${XDG_CACHE_HOME:-$HOME/.cache}/dockhil-vcan
fi
mkdir -p "$CACHE_ROOT" || { warn "cannot create cache dir $CACHE_ROOT"; exit 125; }

REQUIRED_MODS=(virtio_ring virtio virtio_pci_legacy_dev virtio_pci_modern_dev virtio_pci
               netfs fscache 9pnet 9pnet_virtio 9p can can-raw can-dev vcan)
OPTIONAL_MODS=(can-bcm can-gw can-isotp can-j1939)

# The guest's /init (busybox sh). It reads dockhil_job=<dir> from the kernel command line and
# runs <dir>/guest.sh (written by the host for each run) chrooted into the host root.
read -r -d '' INIT_SCRIPT <<'EOF_INIT'
#!/bin/busybox sh
/bin/busybox mkdir -p /bin /proc /sys /dev /mnt
/bin/busybox --install -s /bin
export PATH=/bin
mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev 2>/dev/null
exec </dev/console >/dev/console 2>&1
say() { echo "dockhil-init: $*"; }
fail() { say "FATAL: $*"; sync; poweroff -f; sleep 5; exit 1; }
job=
p9opts=
for w in $(cat /proc/cmdline); do
  case "$w" in
    dockhil_job=*) job=${w#dockhil_job=} ;;
    dockhil_9p=*) p9opts=${w#dockhil_9p=} ;;
  esac
done
[ -n "$job" ] || fail "no dockhil_job= on the kernel command line"
while read -r m; do
  [ -n "$m" ] || continue
  insmod "/lib/modules/$m" || fail "insmod $m"
done </modules.order
while read -r m; do
  [ -n "$m" ] || continue
  insmod "/lib/modules/$m" 2>/dev/null || say "optional module $m not loaded"
done </modules.optional
mount -t 9p -o "trans=virtio,version=9p2000.L,msize=262144${p9opts:+,$p9opts}" host /mnt || fail "mount 9p host root"
# The job dir (command, status, output) is a second, uncached export mounted over its own path,
# so that what the guest writes there reaches the host at once even when / is cached.
mount -t 9p -o trans=virtio,version=9p2000.L,msize=262144 job "/mnt$job" || fail "mount 9p job dir"
mount -t proc proc /mnt/proc || fail "mount /mnt/proc"
mount -t sysfs sysfs /mnt/sys || fail "mount /mnt/sys"
mount -t devtmpfs devtmpfs /mnt/dev || fail "mount /mnt/dev"
mkdir -p /mnt/dev/shm /mnt/dev/pts
mount -t tmpfs -o mode=1777 tmpfs /mnt/dev/shm || fail "mount /mnt/dev/shm"
mount -t devpts -o gid=5,mode=620,ptmxmode=666 devpts /mnt/dev/pts 2>/dev/null
[ -f "/mnt$job/guest.sh" ] || fail "$job/guest.sh not visible in the guest"
# Network: loopback with a multicast route (UDP multicast tests) and the vcan interfaces, with
# busybox ip (static, no 9p round-trips). If anything fails here, guest.sh retries with the host's
# iproute2 ip, which certainly knows "type vcan".
netok=1
ip link set dev lo up || netok=0
ip link set dev lo multicast on || netok=0
ip route add 224.0.0.0/4 dev lo || netok=0
for i in $(cat "/mnt$job/ifaces"); do
  ip link add dev "$i" type vcan 2>/dev/null && { [ ! -e "/mnt$job/fd" ] || ip link set dev "$i" mtu 72; } &&
    ip link set dev "$i" up || netok=0
done
[ "$netok" = 1 ] && : >"/mnt$job/net.ok"
say "starting $job/guest.sh"
chroot /mnt /usr/bin/env -i /bin/bash --noprofile --norc "$job/guest.sh" "$job"
say "guest.sh exited with $?"
sync
poweroff -f
sleep 5
EOF_INIT

# Resolve the module load order from modules.dep (dependencies first).
declare -A DEP_LINE=() MOD_SEEN=()
MOD_ORDER=()
load_modules_dep() {
  local line path name
  if [ ! -s "$KMODS/modules.dep" ]; then
    depmod -b / "$KVER" || return 1
  fi
  while IFS= read -r line; do
    path=${line%%:*}
    name=${path##*/}; name=${name%%.ko*}; name=${name//-/_}
    DEP_LINE[$name]=$line
  done <"$KMODS/modules.dep"
}
mod_is_builtin() {   # $1 = normalised name
  [ -f "$KMODS/modules.builtin" ] || return 1
  sed 's|.*/||; s|\.ko$||; s|-|_|g' "$KMODS/modules.builtin" | grep -qx "$1"
}
visit_mod() {   # $1 = module path relative to $KMODS, or a name
  local name=${1##*/}; name=${name%%.ko*}; name=${name//-/_}
  [ -n "${MOD_SEEN[$name]:-}" ] && return 0
  local line=${DEP_LINE[$name]:-}
  if [ -z "$line" ]; then
    mod_is_builtin "$name" && { MOD_SEEN[$name]=builtin; return 0; }
    return 1
  fi
  MOD_SEEN[$name]=1
  local deps d
  read -r -a deps <<<"${line#*:}"
  # modules.dep lists the dependencies so that the last one must be loaded first.
  local n=${#deps[@]} k
  for ((k = n - 1; k >= 0; k--)); do visit_mod "${deps[k]}" || return 1; done
  MOD_ORDER+=("${line%%:*}")
}

build_initramfs() {   # $1 = output dir (empty, to be filled)
  local out=$1 root m src dst
  root=$(mktemp -d "$out/root.XXXXXX") || return 1
  mkdir -p "$root"/{bin,dev,proc,sys,mnt,lib/modules} || return 1
  cp "$BUSYBOX" "$root/bin/busybox" || return 1
  printf '%s\n' "$INIT_SCRIPT" >"$root/init" && chmod 755 "$root/init" || return 1
  load_modules_dep || { warn "cannot read $KMODS/modules.dep"; return 1; }
  for m in "${REQUIRED_MODS[@]}"; do
    visit_mod "$m" || { warn "kernel $KVER has no module '$m'"; return 1; }
  done
  local n_req=${#MOD_ORDER[@]}
  for m in "${OPTIONAL_MODS[@]}"; do visit_mod "$m" || true; done
  : >"$root/modules.order"; : >"$root/modules.optional"
  local idx=0 list
  for m in "${MOD_ORDER[@]}"; do
    src=$KMODS/$m
    dst=${m%.xz}; dst=${dst%.zst}; dst=${dst%.gz}
    mkdir -p "$root/lib/modules/$(dirname "$dst")"
    case "$m" in   # busybox insmod wants plain .ko: decompress here, on the host
      *.ko.xz)  xz -dc "$src" >"$root/lib/modules/$dst" ;;
      *.ko.zst) zstd -qdc "$src" >"$root/lib/modules/$dst" ;;
      *.ko.gz)  gzip -dc "$src" >"$root/lib/modules/$dst" ;;
      *)        cp "$src" "$root/lib/modules/$dst" ;;
    esac || { warn "cannot copy module $m"; return 1; }
    if [ "$idx" -lt "$n_req" ]; then list=modules.order; else list=modules.optional; fi
    echo "$dst" >>"$root/$list"
    idx=$((idx + 1))
  done
  (cd "$root" && find . -print0 | LC_ALL=C sort -z | cpio --null -o -H newc --quiet) \
    | gzip -1 >"$out/initramfs.cpio.gz" || return 1
  cp "/boot/vmlinuz-$KVER" "$out/vmlinuz" || return 1
  tr '\n' ' ' <"$root/modules.order" >"$out/modules.txt"
  rm -rf "$root"
}

RECIPE_HASH=$( { echo "$INITRAMFS_FORMAT"; printf '%s\n' "$INIT_SCRIPT" "${REQUIRED_MODS[*]}" "${OPTIONAL_MODS[*]}";
                 stat -c '%s %Y' "/boot/vmlinuz-$KVER" "$KMODS/modules.dep" "$BUSYBOX"; } | sha256sum | cut -c1-12)
CACHE_DIR=$CACHE_ROOT/$KVER-$RECIPE_HASH
if [ ! -s "$CACHE_DIR/initramfs.cpio.gz" ] || [ ! -s "$CACHE_DIR/vmlinuz" ]; then
  exec 9>"$CACHE_ROOT/.lock"
  flock 9
  if [ ! -s "$CACHE_DIR/initramfs.cpio.gz" ] || [ ! -s "$CACHE_DIR/vmlinuz" ]; then
    echo "$PROG: building guest initramfs for kernel $KVER in $CACHE_DIR" >&2
    tmpb=$(mktemp -d "$CACHE_ROOT/.build.XXXXXX") || exit 125
    if ! build_initramfs "$tmpb"; then rm -rf "$tmpb"; warn "initramfs build failed"; exit 125; fi
    rm -rf "$CACHE_DIR"
    mv "$tmpb" "$CACHE_DIR" || { rm -rf "$tmpb"; exit 125; }
    # Old builds of the same kernel version are stale now.
    for old in "$CACHE_ROOT/$KVER"-*; do [ "$old" = "$CACHE_DIR" ] || rm -rf "$old"; done
  fi
  flock -u 9
  exec 9>&-
fi
dbg "cache $CACHE_DIR; modules: $(cat "$CACHE_DIR/modules.txt" 2>/dev/null)"

# ---------------------------------------------------------------------------------------------
# Job directory on the shared filesystem (the guest sees the host's / at its /).
TMPBASE=${TMPDIR:-/tmp}
[[ "$TMPBASE" =~ ^/[A-Za-z0-9_./-]*$ ]] || TMPBASE=/tmp
TMPBASE=$(cd "$TMPBASE" && pwd -P) || TMPBASE=/tmp
JOB=$(mktemp -d "$TMPBASE/dockhil-vcan.XXXXXXXX") || { warn "cannot create a temp dir"; exit 125; }
chmod 755 "$JOB"
CWD=$(pwd -P)

# Environment for the command: everything exported here, except shell bookkeeping.
{
  for n in $(compgen -e); do
    case "$n" in _|SHLVL|PWD|OLDPWD|BASH_*|BASHOPTS|SHELLOPTS|DOCKHIL_IN_VCAN_GUEST|DOCKHIL_VCAN_IFACES) continue ;; esac
    [[ "$n" =~ ^[A-Za-z_][A-Za-z0-9_]*$ ]] || continue
    printf 'export %s=%q\n' "$n" "${!n}"
  done
  echo "export DOCKHIL_IN_VCAN_GUEST=1"
  printf 'export DOCKHIL_VCAN_IFACES=%q\n' "${IFACES[*]}"
  printf 'umask %s\n' "$(umask)"
} >"$JOB/env.sh"
{
  printf 'IFACES=('; printf '%q ' "${IFACES[@]}"; printf ')\n'
  printf 'CWD=%q\n' "$CWD"
  printf 'CMD=('; printf '%q ' "$@"; printf ')\n'
} >"$JOB/params.sh"
printf '%s\n' "${IFACES[@]}" >"$JOB/ifaces"
[ "$FD_MTU" = 1 ] && : >"$JOB/fd"

# Runs as root inside the guest, chrooted into the host root, with an empty environment.
cat >"$JOB/guest.sh" <<'EOF_GUEST'
#!/bin/bash
job=$1
export PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
status() { echo "$1" >"$job/status.tmp" && mv -f "$job/status.tmp" "$job/status"; }
. "$job/params.sh" || { echo "guest: cannot read params" >>"$job/stderr"; status 125; exit 0; }
# /init normally did this already with busybox ip (then net.ok exists); else use iproute2.
net_setup() {
  ip link set dev lo up || return 1
  ip link set dev lo multicast on || return 1
  ip route replace 224.0.0.0/4 dev lo || return 1
  for i in "${IFACES[@]}"; do
    [ -e "/sys/class/net/$i" ] || ip link add dev "$i" type vcan || return 1
    if [ -e "$job/fd" ]; then ip link set dev "$i" down && ip link set dev "$i" mtu 72 || return 1; fi
    ip link set dev "$i" up || return 1
  done
}
if [ ! -e "$job/net.ok" ]; then
  net_setup >>"$job/stderr" 2>&1 || { echo "with-vcan (guest): network setup failed" >>"$job/stderr"; status 125; exit 0; }
fi
. "$job/env.sh"
cd "$CWD" || { echo "with-vcan (guest): cannot cd to $CWD" >>"$job/stderr"; status 125; exit 0; }
touch "$job/started"
"${CMD[@]}" </dev/null >>"$job/stdout" 2>>"$job/stderr"
status $?
EOF_GUEST
chmod 755 "$JOB/guest.sh"
: >"$JOB/stdout"; : >"$JOB/stderr"; : >"$JOB/console.log"

# 9p options for the host root. cache=loose (guest page cache, no coherence with later host
# changes) makes exec-heavy commands ~1.5x faster than the uncached default; set
# DOCKHIL_VCAN_9P_OPTS=cache=none for strict coherence.
P9OPTS=${DOCKHIL_VCAN_9P_OPTS-cache=loose}
[[ "$P9OPTS" =~ ^[A-Za-z0-9_=,.]*$ ]] || die "bad DOCKHIL_VCAN_9P_OPTS"
# TCG threading: thread=single (one host thread round-robins the vCPUs) was 2-3x faster here than
# multi-threaded TCG for exec-heavy test runs on a busy 2-core host.
TCGOPTS=${DOCKHIL_VCAN_TCG-thread=single}
MEM=${DOCKHIL_VCAN_MEM:-2048}
SMP=${DOCKHIL_VCAN_SMP:-2}
if [ "$(id -u)" -eq 0 ]; then SECMODEL=passthrough; else SECMODEL=none; fi

KDESC=$KVER; [ -n "$KPKGVER" ] && KDESC="$KVER, Debian ${KPKGVER}"
echo "$PROG: no SocketCAN in this kernel; running in a QEMU guest (kernel $KDESC)" >&2

TPID=""; TAILPIDS=()
qemu_cleanup() {
  local p
  if [ -n "$TPID" ] && kill -0 "$TPID" 2>/dev/null; then
    kill -TERM "$TPID" 2>/dev/null
    wait "$TPID" 2>/dev/null
  fi
  for p in "${TAILPIDS[@]}"; do kill "$p" 2>/dev/null; wait "$p" 2>/dev/null; done
  TAILPIDS=()
  if [ "${DOCKHIL_VCAN_DEBUG:-0}" = 1 ]; then
    warn "kept job dir $JOB (console.log, stdout, stderr, status)"
  else
    rm -rf "$JOB"
  fi
}
trap qemu_cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

T0=$(date +%s.%N)
# `timeout` (not --foreground) puts QEMU in its own process group; it is killed with TERM on
# timeout, KILL 10 s later. QEMU's own stdio is not used (serial goes to a file).
timeout -k 10 "$TIMEOUT" qemu-system-x86_64 \
  -name dockhil-vcan -accel "tcg${TCGOPTS:+,$TCGOPTS}" -cpu "${DOCKHIL_VCAN_CPU:-max}" -smp "$SMP" -m "$MEM" \
  -nographic -no-reboot -monitor none -serial "file:$JOB/console.log" -parallel none \
  -nic none -kernel "$CACHE_DIR/vmlinuz" -initrd "$CACHE_DIR/initramfs.cpio.gz" \
  -virtfs "local,path=/,mount_tag=host,security_model=$SECMODEL,id=host,multidevs=remap" \
  -virtfs "local,path=$JOB,mount_tag=job,security_model=$SECMODEL,id=job" \
  -append "console=ttyS0 quiet panic=-1 mitigations=off rdinit=/init dockhil_job=$JOB${P9OPTS:+ dockhil_9p=$P9OPTS}" \
  </dev/null >"$JOB/qemu.log" 2>&1 &
TPID=$!

# Stream the command's output (and in debug mode the console) while the guest runs.
tail -n +1 -f --pid="$TPID" "$JOB/stdout" & TAILPIDS+=($!)
tail -n +1 -f --pid="$TPID" "$JOB/stderr" >&2 & TAILPIDS+=($!)
if [ "${DOCKHIL_VCAN_DEBUG:-0}" = 1 ]; then
  tail -n +1 -f --pid="$TPID" "$JOB/console.log" | sed -u 's/^/[guest] /' >&2 & TAILPIDS+=($!)
fi

wait "$TPID"; QRC=$?
TPID=""
for p in "${TAILPIDS[@]}"; do wait "$p" 2>/dev/null; done
TAILPIDS=()
T1=$(date +%s.%N)
dbg "QEMU exit $QRC after $(awk -v a="$T0" -v b="$T1" 'BEGIN{printf "%.1f", b-a}') s"

show_console() {   # last $1 lines of the guest console, without terminal escapes
  tr -d '\r' <"$JOB/console.log" | sed 's/\x1b\[[0-9;?]*[A-Za-z]//g; s/\x1b[a-z]//g' \
    | grep -v '^[[:space:]]*$' | tail -n "$1" | sed 's/^/  | /' >&2
}
if [ "$QRC" -eq 124 ] && [ "$TIMEOUT" -ne 0 ] && [ ! -s "$JOB/status" ]; then
  warn "timed out after ${TIMEOUT}s; QEMU killed"
  exit 124
fi
if [ -s "$JOB/status" ]; then
  # (A status with QRC 124: the command finished, the guest's power-off came too late.)
  RC=$(cat "$JOB/status")
  [[ "$RC" =~ ^[0-9]+$ ]] || RC=125
  if [ "$RC" -eq 125 ] && [ ! -e "$JOB/started" ]; then
    warn "guest setup failed; last console lines:"
    show_console 20
  fi
  exit "$RC"
fi
warn "the QEMU guest exited (status $QRC) without reporting the command's exit status"
warn "last lines of the guest console (DOCKHIL_VCAN_DEBUG=1 keeps the whole log):"
show_console 30
if [ -s "$JOB/qemu.log" ]; then
  warn "QEMU said:"; tail -n 10 "$JOB/qemu.log" | sed 's/^/  | /' >&2
fi
exit 125
