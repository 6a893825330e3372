"""The paper's procedure (Rosman & Ramamoorthy, ICRA 2010), stage by stage.

Demonstrations, MC control, MWAL (Algorithm 1), the primitive library, composition in the
game against nature (Algorithm 2), assessment, and the pipeline that runs them all
(``nature-game reproduce``).
"""
