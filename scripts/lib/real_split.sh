# shellcheck shell=bash
# Shared by scripts/real_finetune.sh and scripts/real_lhmap.sh (source it): the raw drive of
# $DRIVE (sequence 90) split into a training block (frames 0-35, sequence 91) and a contiguous
# validation block (frames 36-50, sequence 92), laid out as KITTI odometry sequences of links
# under $SPLIT with the poses refined by scripts/real_drive.sh ($REAL/poses_refined.txt), and the
# training block's own voxel map and random LHMap (its 36 scans only) under $SPLIT/maps.
# Environment (defaults here): BUILD_DIR (build), DRIVE (../shared/data/kitti-raw-0009), REAL
# (out/real), SPLIT (data/real_split), DESKEW (false: build-map's map.deskew, the raw drive's
# sweeps de-skewed, docs/maps.md); LHMAP is the built lhmap.
BUILD_DIR=${BUILD_DIR:-build}
DRIVE=${DRIVE:-../shared/data/kitti-raw-0009}
REAL=${REAL:-out/real}
SPLIT=${SPLIT:-data/real_split}
DESKEW=${DESKEW:-false}
LHMAP="$BUILD_DIR/apps/lhmap"

# make_block SEQ FIRST LAST: frames FIRST..LAST of sequence 90 as sequence SEQ (links, renumbered).
make_block() {
  local seq=$1 first=$2 last=$3 dir="$SPLIT/sequences/$1" drive_abs
  [[ -f "$SPLIT/poses/$seq.txt" ]] && return 0
  drive_abs=$(cd "$DRIVE" && pwd)
  mkdir -p "$dir/image_2" "$dir/velodyne" "$SPLIT/poses"
  cp "$drive_abs/sequences/90/calib.txt" "$dir/calib.txt"
  for ((i = first; i <= last; ++i)); do
    local src new
    src=$(printf '%06d' "$i"); new=$(printf '%06d' $((i - first)))
    ln -sf "$drive_abs/sequences/90/image_2/$src.png" "$dir/image_2/$new.png"
    ln -sf "$drive_abs/sequences/90/velodyne/$src.bin" "$dir/velodyne/$new.bin"
  done
  sed -n "$((first + 1)),$((last + 1))p" "$drive_abs/sequences/90/times.txt" > "$dir/times.txt"
  sed -n "$((first + 1)),$((last + 1))p" "$REAL/poses_refined.txt" > "$SPLIT/poses/$seq.tmp"
  mv "$SPLIT/poses/$seq.tmp" "$SPLIT/poses/$seq.txt"
}

# make_real_split: both blocks, and the training block's map and random LHMap (once).
make_real_split() {
  [[ -f "$REAL/poses_refined.txt" ]] || {
    echo "$(basename "$0"): run scripts/real_drive.sh first ($REAL/poses_refined.txt)" >&2
    exit 1
  }
  make_block 91 0 35
  make_block 92 36 50
  mkdir -p "$SPLIT/maps"
  if [[ ! -f "$SPLIT/maps/91.lhmap" ]]; then
    "$LHMAP" build-map --dataset "$SPLIT" --sequence 91 --set map.deskew="$DESKEW" \
      --out "$SPLIT/maps/91.pcd"
    "$LHMAP" make-lhmap --dataset "$SPLIT" --sequence 91 --map "$SPLIT/maps/91.pcd" \
      --select random --points-per-frame 1500 --out "$SPLIT/maps/91.lhmap"
  fi
}
