# Bad input tried as an attacker would (issue 18): one test per finding (docs/output.md).
endless_analysis_test(test_input input
  SPLIT f01=f01_devices f02=f02_same_file f03=f03_hang f04=f04_overflow f05=f05_bounded_read
        f06=f06_huge_grid f07=f07_forces_many f08=f08_partial_output
        f09=f09_refused_first,f09_image_fields f10=f10_names_values
        f11=f11_stale_points,f11_consistency f12=f12_messages f13=*)
