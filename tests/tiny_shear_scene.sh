# Sourced by the checkpointed-job tests: the small simple-shear scene they run, in one place.
#   tiny_shear_scene COUNT INERTIAL_NUMBER STRAIN OUTPUT_FILE [OUTPUT_KEYS] [MORE_TABLES]
# prints the TOML; OUTPUT_KEYS are extra lines of [output], MORE_TABLES extra tables after it.
tiny_shear_scene() {
  cat <<TOML
[scene]
type = "simple_shear"
[particles]
count = $1
[contact]
stiffness = 1e8
restitution = 0.804
friction = 0.5
[shear]
p_star = 0.01
inertial_number = $2
[preparation]
pressure_tolerance = 0.1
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
