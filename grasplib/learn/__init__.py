"""Learning to rank grasps: SVM-rank (Joachims 2002) as used by Jiang 2011 §IV-C."""
