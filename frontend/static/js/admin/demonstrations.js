// Demonstrations: a placeholder until recording from the dashboard exists.
import { startPage } from "./common.js";

startPage();
