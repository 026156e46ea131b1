"""Accuracy of the filter's joint angles against a marker-based reference (paper §3.5, §4): RMSD, CC, SPM.

kinescore.evaluation.metrics (RMSD, CC, summaries), .uiprmd (`kinescore evaluate` on UI-PRMD:
evaluate_uiprmd, kinect_own_angles), .baselines (the methods compared), .figures. Nothing is imported
here: `kinescore evaluate --help` stays quick, and the [eval] extra (spm1d, OneEuroFilter) is needed
only by the modules that use it.
"""
