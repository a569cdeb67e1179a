# Sourced by check_bags.sh and check_node.sh (with $here set): makes or reuses the venv $venv
# ($ROS_VENV, by default .venv-ros) and installs the packages of requirements.txt into it.
venv="${ROS_VENV:-.venv-ros}"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/pip" install -q -r "$here/requirements.txt"
