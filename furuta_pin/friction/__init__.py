"""LuGre friction identification (Acosta section 2.3, Appendix B) and its command line."""
