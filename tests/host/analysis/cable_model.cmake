# The cable model (docs/cable-model.md): pulley and ea_n fields, stiffness against finite
# differences, `endless kinematics` and `endless stiffness`.
endless_analysis_test(test_cable_model)
