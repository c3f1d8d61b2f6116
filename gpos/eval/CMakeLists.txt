# eval: metrics (COCO mAP, ROC AUC, PCK/EPE, MPJPE/PA-MPJPE, F1) and reports.
gpos_add_component(gpos_eval DEPS gpos_core)
