"""Plots (matplotlib, Agg backend) and VTK/STL export for ParaView."""
