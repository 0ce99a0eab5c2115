# Sourced by the checkpointed-job tests: prints the small simple-shear scene they run
# (tests/small_shear_scene.toml, shared with the C++ checkpoint tests) and its run tables.
#   tiny_shear_scene COUNT INERTIAL_NUMBER STRAIN OUTPUT_FILE [OUTPUT_KEYS] [MORE_TABLES]
# OUTPUT_KEYS are extra lines of [output], MORE_TABLES extra tables after it.
tiny_shear_scene_file="$(dirname "${BASH_SOURCE[0]}")/small_shear_scene.toml"
tiny_shear_scene() {
  sed -e "s/^count = .*/count = $1/" -e "s/^inertial_number = .*/inertial_number = $2/" "$tiny_shear_scene_file"
  cat <<TOML
[run]
strain = $3
[steady]
min_strain = 0.1
window_strain = 0.3
[output]
file = "$4"
${5:-}
${6:-}
TOML
}
