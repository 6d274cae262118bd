//! Exchange formats: a small STEP Part 21 writer shared by IFC4 and STEP AP214 export, and FEM solver input.
