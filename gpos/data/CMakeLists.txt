# data: dataset readers (COCO-WholeBody, HanCo, HaGRID, the twin's own formats) into common samples.
gpos_add_component(gpos_data DEPS gpos_core)
